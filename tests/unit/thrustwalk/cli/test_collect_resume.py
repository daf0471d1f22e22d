"""``collect`` resumes only episodes recorded under the same plan AND the same collection config."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from shared.config.stack import load_stack
from shared.mcap_io import McapFileWriter
from thrustwalk.cli.collect import collection_hash, episode_done

PLAN: dict[str, Any] = {"name": "episode_0000", "gait": "trot", "sim_seed": 3}


def _episode(out: Path, sidecar: dict[str, Any], *, finished: bool = True) -> None:
    writer = McapFileWriter(out / "episode_0000.mcap")
    if finished:
        writer.close()
    (out / "episode_0000.json").write_text(json.dumps(sidecar))


def test_same_plan_and_collection_config_is_done(tmp_path: Path) -> None:
    _episode(tmp_path, {"plan": PLAN, "collection_hash": "cccc", "stack_hash": "aaaa"})
    assert episode_done(tmp_path, PLAN, "cccc", stack_hash="bbbb")  # a CRD-only change


def test_another_collection_config_runs_again(tmp_path: Path) -> None:
    _episode(tmp_path, {"plan": PLAN, "collection_hash": "cccc", "stack_hash": "aaaa"})
    # the whole config's hash does not rescue a sidecar that has a collection hash
    assert not episode_done(tmp_path, PLAN, "dddd", stack_hash="aaaa")


def test_sidecars_from_before_the_collection_hash_match_on_the_stack_hash(tmp_path: Path) -> None:
    _episode(tmp_path, {"plan": PLAN, "stack_hash": "aaaa"})
    assert episode_done(tmp_path, PLAN, "cccc", stack_hash="aaaa")
    assert not episode_done(tmp_path, PLAN, "cccc", stack_hash="bbbb")
    assert not episode_done(tmp_path, PLAN, "cccc")


def test_the_collection_hash_ignores_only_what_collect_never_runs() -> None:
    base = collection_hash(load_stack([]))
    crd_only = [
        "mpc.crd.thrust_weight=0.01",  # the crd mode's R: collect runs nominal or none
        "mpc.crd.jacobian_time_constant_s=0.2",
        "crd.train.lr=0.01",
        "crd.checkpoint=models/other.npz",
        "crd.data.stride_ticks=2",
    ]
    for override in crd_only:
        assert collection_hash(load_stack([override])) == base, override
    for override in [
        "mpc.weights.thrust=0.01",
        "mpc.excitation.hold_s=0.1",
        "crd.collect.push_force_n=[20.0, 40.0]",
        "sim.domain.friction=[0.6, 0.6]",
    ]:
        assert collection_hash(load_stack([override])) != base, override


def test_sidecars_without_a_hash_run_again(tmp_path: Path) -> None:
    _episode(tmp_path, {"plan": PLAN})
    assert not episode_done(tmp_path, PLAN, "aaaa", stack_hash="aaaa")


def test_another_plan_an_unfinished_file_or_a_bad_sidecar_run_again(tmp_path: Path) -> None:
    _episode(tmp_path, {"plan": {**PLAN, "sim_seed": 4}, "collection_hash": "aaaa"})
    assert not episode_done(tmp_path, PLAN, "aaaa")
    assert not episode_done(tmp_path / "missing", PLAN, "aaaa")
    (tmp_path / "episode_0000.json").write_text("{not json")
    assert not episode_done(tmp_path, PLAN, "aaaa")


def test_a_recording_without_its_footer_runs_again(tmp_path: Path) -> None:
    _episode(tmp_path, {"plan": PLAN, "collection_hash": "aaaa"}, finished=False)
    assert not episode_done(tmp_path, PLAN, "aaaa")
