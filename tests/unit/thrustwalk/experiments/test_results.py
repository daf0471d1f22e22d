"""The one JSON shape (thrustwalk.experiments.results), config hashes, aggregation and tables."""

from __future__ import annotations

import platform
from pathlib import Path

import msgspec
import pytest

from thrustwalk.episode import EpisodeSpec
from thrustwalk.experiments.criteria import PushOutcome
from thrustwalk.experiments.grid import PushTrial
from thrustwalk.experiments.push import push_metrics, sweep_checks, sweep_metrics, trial_row
from thrustwalk.experiments.results import (
    ControllerResult,
    EvalResult,
    GaitMetrics,
    PushMetrics,
    TransferMetrics,
    combine_hashes,
    config_hash,
    cpu_description,
    decode,
    encode,
)
from thrustwalk.experiments.runner import JobResult
from thrustwalk.experiments.tables import markdown, text_summary


def outcome(recovered: bool) -> PushOutcome:
    return PushOutcome(
        fell=not recovered,
        recovered=recovered,
        recovery_time_s=0.8 if recovered else None,
        max_roll_deg=12.0 if recovered else 61.0,
        fall_time_s=None if recovered else 3.2,
        pre_push_max_roll_deg=2.0,
    )


def job(key: str, recovered: bool | None) -> JobResult:
    if recovered is None:
        return JobResult(key, {}, None, None, "ffff", error="EpisodeError: sim exited")
    return JobResult(key, {"roll_rmse_deg": 3.0}, outcome(recovered), None, f"h{key}")


def push_trial(controller: str, force: float, direction: str, seed: int) -> PushTrial:
    return PushTrial(controller, force, direction, seed, 2.0, 0.5, 3.0)  # type: ignore[arg-type]


def result_of(kind: str, metrics: object, error: str | None = None) -> EvalResult:
    ctrl = ControllerResult(metrics=metrics, seeds=[0], config_hash="abc", error=error)  # type: ignore[arg-type]
    return EvalResult(
        eval=kind,
        title=kind,
        command=["thrustwalk", "eval", kind],
        backend="stack",
        wall_s=1.0,
        protocol={},
        controllers={"nominal": ctrl},
    )


GAIT = GaitMetrics(
    roll_rmse_deg=1.0,
    pitch_rmse_deg=1.0,
    max_abs_roll_deg=4.0,
    mean_thrust_n=12.0,
    forward_distance_m=5.0,
    sim_time_s=20.0,
    fell=False,
    fall_time_s=None,
)


@pytest.mark.parametrize(
    ("kind", "metrics"),
    [
        ("push", push_metrics([job("a", True)])),
        ("sweep", sweep_metrics([(push_trial("nominal", 5.0, "+y", 0), job("a", True))])),
        ("cat", GAIT),
        ("transfer", TransferMetrics(closed_loop=GAIT, offline_rmse_rad_s2=[1.0, 2.0, 3.0])),
    ],
)
def test_every_eval_has_one_shape_that_round_trips(kind: str, metrics: object) -> None:
    r = result_of(kind, metrics)
    back = decode(encode(r))
    assert back == r
    assert type(back.controllers["nominal"].metrics) is type(metrics)
    doc = encode(r).decode()
    for key in ('"controllers"', '"metrics"', '"seeds"', '"config_hash"', '"episodes"'):
        assert key in doc
    assert "nominal" in markdown(r) and "nominal" in text_summary(r)


def test_a_failed_controller_is_reported_in_the_tables() -> None:
    r = result_of("push", None, error="no CRD checkpoint")
    assert not r.ok()
    assert "not run" in markdown(r) and "no CRD checkpoint" in markdown(r)
    assert "FAILED nominal: no CRD checkpoint" in text_summary(r)


def test_config_hash_is_stable_and_sees_every_override(tmp_path: Path) -> None:
    spec = EpisodeSpec(scenario="push", controller="nominal", seed=1)
    h = config_hash(spec.load())
    assert h == config_hash(spec.load()) and len(h) == 16
    other = EpisodeSpec(scenario="push", controller="nominal", seed=1, overrides=("sim.seed=2",))
    assert config_hash(other.load()) != h
    assert config_hash(EpisodeSpec(scenario="push", controller="crd", seed=1).load()) != h
    moved = msgspec.structs.replace(spec.load(), configs_dir=str(tmp_path))
    assert config_hash(moved) == h  # the checkout's location is not part of the config
    assert combine_hashes([h]) == h
    assert combine_hashes([h, h]) != h and combine_hashes([h, "x"]) != combine_hashes(["x", h])


def test_sweep_aggregation_and_the_issue_checks() -> None:
    pairs_n = [
        (push_trial("nominal", 5.0, "+y", 0), job("n1", True)),
        (push_trial("nominal", 5.0, "-y", 0), job("n2", True)),
        (push_trial("nominal", 40.0, "+y", 0), job("n3", False)),
        (push_trial("nominal", 40.0, "-y", 0), job("n4", None)),
    ]
    m = sweep_metrics(pairs_n)
    assert (m.n_episodes, m.n_recovered, m.n_fell, m.n_errors) == (4, 2, 1, 1)
    assert m.success_rate == pytest.approx(2 / 3, abs=1e-4)  # errors are not counted as trials
    assert m.by_force == {"5": 1.0, "40": 0.0}
    assert m.by_force_direction["40"] == {"+y": 0.0, "-y": 0.0}
    better = msgspec.structs.replace(m, by_force={"5": 1.0, "40": 0.5}, success_rate=0.9)
    ctrls = {
        "nominal": ControllerResult(metrics=m, seeds=[0], config_hash="a"),
        "crd": ControllerResult(metrics=better, seeds=[0], config_hash="b"),
    }
    assert sweep_checks(ctrls) == {
        "crd_ge_nominal_every_force": True,
        "crd_gt_nominal_overall": True,
    }
    row = trial_row(*pairs_n[3])
    assert row["error"] == "EpisodeError: sim exited" and row["recovered"] is None


def test_push_metrics_over_seeds() -> None:
    m = push_metrics([job("a", True), job("b", False)])
    assert isinstance(m, PushMetrics)
    assert m.fell and not m.recovered and m.n_recovered == 1 and m.recovery_time_s == 0.8
    assert m.max_roll_deg == 61.0 and m.fall_time_s == 3.2
    assert push_metrics([job("c", None)]) is None


def test_cpu_description_names_model_and_simd_level(tmp_path: Path) -> None:
    info = tmp_path / "cpuinfo"
    block = "processor\t: {i}\nmodel name\t: AMD EPYC\nflags\t\t: fpu sse4_2 avx avx2 fma\n\n"
    info.write_text(block.format(i=0) + block.format(i=1))
    assert cpu_description(info) == "AMD EPYC; sse4_2 avx avx2 fma"
    assert cpu_description(tmp_path / "missing") == (platform.processor() or "unknown")
