"""``collect`` resumes only episodes recorded under the same plan AND the same stack config."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from shared.cli.collect import episode_done
from shared.mcap_io import McapFileWriter

PLAN: dict[str, Any] = {"name": "episode_0000", "gait": "trot", "sim_seed": 3}


def _episode(out: Path, sidecar: dict[str, Any], *, finished: bool = True) -> None:
    writer = McapFileWriter(out / "episode_0000.mcap")
    if finished:
        writer.close()
    (out / "episode_0000.json").write_text(json.dumps(sidecar))


def test_same_plan_and_stack_is_done(tmp_path: Path) -> None:
    _episode(tmp_path, {"plan": PLAN, "stack_hash": "aaaa"})
    assert episode_done(tmp_path, PLAN, "aaaa")


def test_another_stack_config_runs_again(tmp_path: Path) -> None:
    _episode(tmp_path, {"plan": PLAN, "stack_hash": "aaaa"})
    assert not episode_done(tmp_path, PLAN, "bbbb")


def test_sidecars_without_a_stack_hash_run_again(tmp_path: Path) -> None:
    _episode(tmp_path, {"plan": PLAN})
    assert not episode_done(tmp_path, PLAN, "aaaa")


def test_another_plan_an_unfinished_file_or_a_bad_sidecar_run_again(tmp_path: Path) -> None:
    _episode(tmp_path, {"plan": {**PLAN, "sim_seed": 4}, "stack_hash": "aaaa"})
    assert not episode_done(tmp_path, PLAN, "aaaa")
    assert not episode_done(tmp_path / "missing", PLAN, "aaaa")
    (tmp_path / "episode_0000.json").write_text("{not json")
    assert not episode_done(tmp_path, PLAN, "aaaa")


def test_a_recording_without_its_footer_runs_again(tmp_path: Path) -> None:
    _episode(tmp_path, {"plan": PLAN, "stack_hash": "aaaa"}, finished=False)
    assert not episode_done(tmp_path, PLAN, "aaaa")
