"""``thrustwalk eval push`` end to end on the real distributed stack, tiny, and the in-process
backend against it: the same episodes give the same numbers. The MPC runs OSQP here, which is
bit-reproducible; proxsuite (the default) is not (last-bit differences between identical
episodes, amplified by the contacts), so with it no two runs of either backend are bit-equal."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from thrustwalk.experiments.criteria import judge_push
from thrustwalk.experiments.grid import PushTrial
from thrustwalk.experiments.inproc import run_inproc
from thrustwalk.experiments.results import PushMetrics, decode

pytestmark = pytest.mark.integration
THRUSTWALK = str(Path(sys.executable).parent / "thrustwalk")
ONSET_S, PUSH_S, WINDOW_S = 0.8, 0.3, 0.5  # a 1.6 s episode
EXACT = ("mpc.solver.backend=osqp",)


def test_eval_push_runs_end_to_end_and_inproc_matches_the_stack(tmp_path: Path) -> None:
    protocol = [f"onset_s={ONSET_S}", f"duration_s={PUSH_S}", f"window_s={WINDOW_S}"]
    argv = [THRUSTWALK, "eval", "push", "--controllers", "none,nominal", "--backend", "stack"]
    argv += ["--out", str(tmp_path), "--json", "--no-progress", "--jobs", "2", "--set", EXACT[0]]
    argv += [x for p in protocol for x in ("--protocol-set", p)]
    out = subprocess.run(argv, capture_output=True, text=True, check=False, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]

    result = decode(out.stdout)
    assert result == decode((tmp_path / "push.json").read_bytes())
    assert result.eval == "push" and result.backend == "stack" and result.ok()
    assert set(result.controllers) == {"none", "nominal"}
    assert (tmp_path / "push_roll.png").stat().st_size > 10_000
    doc = json.loads(out.stdout)["controllers"]["nominal"]
    assert set(doc) >= {"metrics", "seeds", "config_hash", "episodes"} and doc["seeds"] == [0]

    for name, ctrl in result.controllers.items():
        assert isinstance(ctrl.metrics, PushMetrics) and ctrl.metrics.n_episodes == 1
        (row,) = ctrl.episodes
        trial = PushTrial(name, 15.0, "+y", 0, ONSET_S, PUSH_S, WINDOW_S)  # type: ignore[arg-type]
        fresh = run_inproc(trial.spec("push", EXACT), keep_trace=True)
        assert fresh.trace is not None
        verdict = judge_push(
            np.asarray(fresh.trace.t_s),
            np.asarray(fresh.trace.roll_rad),
            onset_s=ONSET_S,
            fall_time_s=fresh.metrics["fall_time_s"],
        )
        same = ("roll_rmse_deg", "mean_thrust_n", "sim_time_s")
        assert {k: row[k] for k in same} == {k: fresh.metrics[k] for k in same}, name
        assert (row["fell"], row["recovered"], row["max_roll_deg"]) == (
            verdict.fell,
            verdict.recovered,
            verdict.max_roll_deg,
        )
        assert row["config_hash"] == ctrl.config_hash
