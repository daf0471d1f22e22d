"""The live push check's plan, push directions, rates and the sweep figure it compares with."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from thrustwalk.experiments.live_push import (
    LivePushPlan,
    fisher_p,
    plan_trials,
    push_vector,
    sweep_rate,
    wilson95,
)
from thrustwalk.experiments.live_stack import process_name
from thrustwalk.experiments.protocol import Direction

DIRS: tuple[Direction, ...] = ("+y", "-y", "+x", "-x")


def test_plan_is_seeded_within_the_sweep_directions_and_one_gait_period() -> None:
    a = plan_trials(LivePushPlan(pushes=40, seed=3), DIRS, 1 / 3)
    b = plan_trials(LivePushPlan(pushes=40, seed=3), DIRS, 1 / 3)
    c = plan_trials(LivePushPlan(pushes=40, seed=4), DIRS, 1 / 3)
    assert [(t.direction, t.wait_s) for t in a] == [(t.direction, t.wait_s) for t in b]
    assert [(t.direction, t.wait_s) for t in a] != [(t.direction, t.wait_s) for t in c]
    assert {t.direction for t in a} == set(DIRS)
    assert all(0.0 <= t.wait_s <= 1 / 3 for t in a)
    assert [t.index for t in a] == list(range(40))


def test_push_vector_turns_with_the_heading_and_not_in_the_world_frame() -> None:
    assert push_vector("+x", 25.0, 0.0, "heading") == (25.0, 0.0, 0.0)
    assert push_vector("-y", 25.0, 0.0, "world") == (0.0, -25.0, 0.0)
    fx, fy, fz = push_vector("+x", 25.0, math.pi / 2, "heading")
    assert (fx, fy, fz) == pytest.approx((0.0, 25.0, 0.0), abs=1e-8)
    assert push_vector("+x", 25.0, math.pi / 2, "world") == (25.0, 0.0, 0.0)
    assert math.hypot(*push_vector("-y", 25.0, 0.7, "heading")) == pytest.approx(25.0)


def test_wilson_interval_and_fisher_p() -> None:
    assert wilson95(0, 0) is None
    lo, hi = wilson95(159, 160) or (0.0, 0.0)
    assert lo == pytest.approx(0.9655, abs=1e-4) and hi == pytest.approx(0.9989, abs=1e-4)
    lo, hi = wilson95(10, 10) or (0.0, 0.0)
    assert lo == pytest.approx(0.7225, abs=1e-4) and hi == 1.0
    assert fisher_p(5, 10, 5, 10) == 1.0
    assert fisher_p(0, 0, 1, 2) is None


def _sweep(path: Path, rows: list[dict[str, object]], model: str = "m1") -> Path:
    path.write_text(
        json.dumps(
            {
                "command": ["thrustwalk", "eval", "sweep"],
                "backend": "inproc",
                "protocol": {"phases": 5},
                "controllers": {"crd": {"episodes": rows, "model": {"model_id": model}}},
            }
        )
    )
    return path


def test_sweep_rate_takes_the_first_source_with_trials_at_the_force(tmp_path: Path) -> None:
    first = _sweep(tmp_path / "a.json", [{"force_n": 30.0, "direction": "+x", "recovered": True}])
    second = _sweep(
        tmp_path / "b.json",
        [
            {"force_n": 25.0, "direction": "+x", "recovered": True},
            {"force_n": 25.0, "direction": "-y", "recovered": False},
            {"force_n": 25.0, "direction": "-y", "recovered": None},  # errored: not judged
        ],
        model="m2",
    )
    got = sweep_rate(25.0, "crd", (tmp_path / "missing.json", first, second))
    assert got["n"] == 2 and got["n_recovered"] == 1 and got["success_rate"] == 0.5
    assert got["by_direction"] == {"+x": 1.0, "-y": 0.0}
    assert got["model_id"] == "m2" and got["source"].endswith("b.json")
    with pytest.raises(FileNotFoundError):
        sweep_rate(40.0, "crd", (first, second))


def test_the_shipped_results_have_the_lockstep_rate_at_25_n() -> None:
    got = sweep_rate(25.0)
    assert got["n"] > 0 and 0.0 <= got["success_rate"] <= 1.0


def test_process_names_follow_the_launcher() -> None:
    assert process_name(["python", "-m", "services.sim", "--set", "x=1"]) == "sim"
    assert process_name(["python", "-m", "web", "--configs", "c"]) == "dashboard"
    assert process_name(["python", "-m", "thrustwalk.cli.main", "up"]) is None
    assert process_name(["python", "script.py"]) is None
