"""The active-set finish: exact on random box QPs from a rough guess, honest when it cannot."""

from __future__ import annotations

import numpy as np

from services.mpc.condense import DenseQp
from services.mpc.refine import refine
from thrustwalk.benchmarks.mpc import exact_box_qp


def test_refine_recovers_the_exact_optimum_from_a_rough_guess() -> None:
    rng = np.random.default_rng(7)
    solved = 0
    for _ in range(50):
        a = rng.normal(size=(12, 12))
        p = a @ a.T + 0.1 * np.eye(12)
        q = rng.normal(size=12) * 20.0
        exact = exact_box_qp(DenseQp(p=p, q=q, x_free=np.zeros(1), b_u=np.zeros((1, 1))), 5.0)
        guess = np.clip(exact + rng.normal(size=12) * 1e-5, 0.0, 5.0)  # an ADMM-grade answer
        x, ok = refine(p, q, guess, 5.0, rounds=4)
        if ok:
            solved += 1
            np.testing.assert_allclose(x, exact, atol=1e-9)
        else:
            np.testing.assert_array_equal(x, guess)  # a failure returns the input
    assert solved == 50


def test_refine_reports_failure_instead_of_a_wrong_answer() -> None:
    p = np.array([[2.0, 1.9], [1.9, 2.0]])
    q = np.array([-10.0, 8.0])
    guess = np.array([5.0, 5.0])  # far from the optimum (5, 0): both "at the upper bound"
    x, ok = refine(p, q, guess, 5.0, rounds=1)
    assert not ok and np.array_equal(x, guess)
    x, ok = refine(p, q, guess, 5.0, rounds=3)
    assert ok
    np.testing.assert_allclose(x, [5.0, 0.0])
