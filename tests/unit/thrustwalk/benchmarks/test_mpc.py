"""The mpc bench runs its closed loop, hits both bounds and matches the exact reference."""

from __future__ import annotations

import msgspec

from services.mpc.service import resolve_from_checkpoint
from shared.config import load_stack
from thrustwalk.benchmarks.mpc import measure


def test_bench_loop_is_exact_and_exercises_the_bounds() -> None:
    cfg = resolve_from_checkpoint(load_stack()).mpc
    res = measure(msgspec.structs.replace(cfg, horizon_steps=20), steps=80, repeats=2)
    assert res["failures"] == 0
    assert res["bound_active_fraction"] > 0.5
    assert res["max_error_rel_fmax"] <= 1e-3
    assert res["solve_us"]["p50"] > 0.0 and res["solve_us_min_of_runs"]["p50"] > 0.0
