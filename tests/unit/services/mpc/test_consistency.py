"""services/mpc/consistency.py: the learned term keeps its weight only while it predicts better."""

from __future__ import annotations

import numpy as np

from services.mpc.consistency import ConsistencyGate
from services.mpc.service import build_loop
from shared.config import load_stack
from tests.unit.crd_helpers import crd_prediction
from tests.unit.services.mpc.test_loop import one, state

DT_S = 0.01
M = np.array([[-0.28, 0.28, -0.28, 0.28], [0.1, 0.1, -0.1, -0.1], [0.0, 0.0, 0.0, 0.0]])
THRUST_N = np.full(4, 5.0)


def _run(gate: ConsistencyGate, true_residual: np.ndarray, predicted: np.ndarray) -> None:
    """Ten steps of a body whose ω̇ is the thrust model plus ``true_residual``."""
    omega = np.zeros(3)
    for k in range(10):
        gate.observe(5 * k, omega.copy(), THRUST_N, M, predicted)
        omega = omega + DT_S * (M @ THRUST_N + true_residual)


def test_a_right_residual_keeps_full_weight_a_wrong_one_is_faded() -> None:
    true = np.array([20.0, -5.0, 1.0])
    right = ConsistencyGate(0.03, DT_S, every_ticks=5)
    _run(right, true, true)
    assert right.err_crd < 1e-9 < right.err_nominal
    assert right.weight() == 1.0
    wrong = ConsistencyGate(0.03, DT_S, every_ticks=5)
    _run(wrong, true, -true)  # error 2x the residual: |e_crd|² = 4 |e_nom|²
    assert wrong.err_crd > 2.0 * wrong.err_nominal
    assert wrong.weight() == 0.0
    half = ConsistencyGate(0.03, DT_S, every_ticks=5)
    _run(half, true, -0.2 * true)  # |e_crd|² = 1.44 |e_nom|²: weight 2 - 1.44
    assert abs(half.weight() - 0.56) < 1e-9


def test_a_gap_between_solves_is_not_scored_and_reset_forgets() -> None:
    gate = ConsistencyGate(0.03, DT_S, every_ticks=5)
    gate.observe(0, np.zeros(3), THRUST_N, M, np.zeros(3))
    gate.observe(15, np.ones(3), THRUST_N, M, np.zeros(3))  # 3 steps later: another interval
    assert gate.err_nominal == gate.err_crd == 0.0
    gate.observe(20, np.full(3, 2.0), THRUST_N, M, np.zeros(3))
    assert gate.err_nominal > 0.0
    gate.reset()
    assert gate.err_nominal == gate.err_crd == 0.0 and gate.weight() == 1.0


def test_the_mpc_loop_scores_each_solve_and_fades_a_residual_the_body_does_not_follow() -> None:
    answers = {}
    for tau in ("null", "0.03"):
        loop = build_loop(
            load_stack(["mpc.mode=crd", f"mpc.crd.consistency_time_constant_s={tau}"])
        )
        for tick in (5, 10):  # a strong roll residual, and the body's rate does not change
            loop.on_crd(crd_prediction(tick, residual=(30.0, 0.0, 0.0)))
            thrust, diag = one(loop.on_state(state(tick), 0.0))
            assert diag.mode_used == "crd"
        answers[tau] = thrust.thrust_n
        if tau == "0.03":
            assert loop.gate is not None and loop.gate.weight() == 0.0
        else:
            assert loop.gate is None
    assert answers["null"] != answers["0.03"]
