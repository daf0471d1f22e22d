"""The exact active-set box-QP solver: optimal on random problems, warm or cold, honest when not.

References: enumeration of every active set for small n (independent of any solver), proxsuite
at eps 1e-12 for larger n, and a KKT check of every answer.
"""

from __future__ import annotations

import itertools

import msgspec
import numpy as np
import numpy.typing as npt
import proxsuite  # type: ignore[import-untyped]
import pytest

from services.mpc.active_set import BoxQpSolver, pdas
from services.mpc.model import CondensedModel
from services.mpc.service import resolve_from_checkpoint
from services.mpc.solver import ActiveSetBackend, make_backend
from shared.config import load_stack
from shared.config.mpc import MpcSolverConfig, MpcWeights
from thrustwalk.benchmarks.mpc import measure

FloatArray = npt.NDArray[np.float64]

# PDAS cycles on this one from a cold start (found by a seeded search over random 3×3 P ≻ 0).
CYCLING_P = np.array([[2.5, 1.6, -2.4], [1.6, 1.6, -2.1], [-2.4, -2.1, 2.9]])
CYCLING_Q = np.array([-1.6, -0.4, 2.0])


def random_problem(
    rng: np.random.Generator, n: int, inside: bool = False
) -> tuple[FloatArray, FloatArray, float]:
    """P ≻ 0 (condition up to ~1e3·n, not an M-matrix), q placing the unconstrained optimum
    partly below 0 and above u (or, ``inside``, strictly within the box), u."""
    a = rng.normal(size=(n, n)) * rng.uniform(0.2, 2.0, size=n)
    p = a @ a.T / n + 10.0 ** rng.uniform(-3.0, 0.0) * np.eye(n)
    u = float(rng.uniform(0.5, 30.0))
    lo_hi = (0.1, 0.9) if inside else (-0.6, 1.6)
    x0 = rng.uniform(*lo_hi, size=n) * u
    return p, -p @ x0, u


def objective(p: FloatArray, q: FloatArray, x: FloatArray) -> float:
    return float(0.5 * x @ p @ x + q @ x)


def assert_kkt(p: FloatArray, q: FloatArray, x: FloatArray, u: float) -> None:
    """x is feasible and optimal: g_F = 0 on free entries, g ≥ 0 at 0, g ≤ 0 at u."""
    assert np.isfinite(x).all()
    assert (x >= 0.0).all() and (x <= u).all()
    g = p @ x + q
    tol = 1e-8 * (np.abs(q).max() + u * np.abs(p).sum(axis=1).max())
    at_lo, at_hi = x == 0.0, x == u
    free = ~(at_lo | at_hi)
    assert np.abs(g[free]).max(initial=0.0) <= tol
    assert (g[at_lo] >= -tol).all() and (g[at_hi] <= tol).all()


def brute_force(p: FloatArray, q: FloatArray, u: float) -> FloatArray:
    """The minimum over every face's minimiser that lies in the box (3ⁿ active sets)."""
    n = q.size
    best, best_x = np.inf, np.zeros(n)
    for labels in itertools.product((0, 1, 2), repeat=n):
        lab = np.array(labels)
        x = np.where(lab == 2, u, 0.0)
        free = lab == 1
        if free.any():
            rhs = -(q[free] + p[np.ix_(free, ~free)] @ x[~free])
            x[free] = np.linalg.solve(p[np.ix_(free, free)], rhs)
        if (x >= -1e-12 * u).all() and (x <= u * (1 + 1e-12)).all():
            f = objective(p, q, np.clip(x, 0.0, u))
            if f < best:
                best, best_x = f, np.clip(x, 0.0, u)
    return best_x


def proxsuite_reference(p: FloatArray, q: FloatArray, u: float) -> FloatArray:
    n = q.size
    qp = proxsuite.proxqp.dense.QP(n, 0, 0, True)
    s = qp.settings
    s.eps_abs, s.eps_rel, s.max_iter, s.verbose = 1e-12, 0.0, 100_000, False
    qp.init(p, q, None, None, None, None, None, np.zeros(n), np.full(n, u))
    qp.solve()
    assert str(qp.results.info.status).endswith("PROXQP_SOLVED")
    return np.clip(np.asarray(qp.results.x, dtype=np.float64), 0.0, u)


def solve_once(
    p: FloatArray, q: FloatArray, u: float, max_iter: int = 500
) -> tuple[FloatArray, str]:
    solver = BoxQpSolver(q.size, u, max_iter=max_iter)
    solver.set_p(p)
    res = solver.solve(q)
    assert res.ok, res.status
    return res.x, res.status


def test_small_problems_match_enumeration_of_all_active_sets() -> None:
    rng = np.random.default_rng(11)
    for _ in range(150):
        p, q, u = random_problem(rng, int(rng.integers(1, 6)))
        x, _ = solve_once(p, q, u)
        assert_kkt(p, q, x, u)
        np.testing.assert_allclose(x, brute_force(p, q, u), rtol=0.0, atol=1e-9 * u)


def test_random_problems_match_proxsuite_at_high_accuracy() -> None:
    rng = np.random.default_rng(12)
    active = inactive = 0
    for i in range(300):
        n = (24, 40, 80)[i % 3] if i % 2 else int(rng.integers(1, 40))
        p, q, u = random_problem(rng, n)
        x, _ = solve_once(p, q, u)
        assert_kkt(p, q, x, u)
        ref = proxsuite_reference(p, q, u)
        np.testing.assert_allclose(x, ref, rtol=0.0, atol=1e-6 * u)
        assert objective(p, q, x) <= objective(p, q, ref) + 1e-12 * (1 + abs(objective(p, q, ref)))
        bound = (x == 0.0) | (x == u)
        active += int(bound.sum())
        inactive += int((~bound).sum())
    assert active > 1000 and inactive > 1000  # both kinds of entries are exercised


def test_interior_optimum_is_the_closed_form_solution_cold_and_warm() -> None:
    rng = np.random.default_rng(13)
    for _ in range(50):
        n = int(rng.integers(1, 41))
        p, q, u = random_problem(rng, n, inside=True)
        closed = np.linalg.solve(p, -q)
        solver = BoxQpSolver(n, u, max_iter=200)
        solver.set_p(p)
        cold = solver.solve(q)
        assert cold.ok and cold.status == "solved" and cold.iterations == 1
        np.testing.assert_allclose(cold.x, closed, rtol=0.0, atol=1e-10 * u)
        solver.solve(-1e3 * np.ones(n))  # every entry at u: a wrong warm start for the next
        warm = solver.solve(q)
        assert warm.ok
        np.testing.assert_allclose(warm.x, closed, rtol=0.0, atol=1e-10 * u)


def test_warm_start_from_a_wrong_active_set_still_converges() -> None:
    rng = np.random.default_rng(14)
    n = 24
    solver = BoxQpSolver(n, 10.0, max_iter=200)
    for k in range(120):
        p, q, u = random_problem(rng, n)
        q *= 10.0 / u  # same u for the whole sequence: rescale the problem to u = 10
        if k % 3 == 0:
            solver.solve(np.full(n, 1e3))  # warm start "everything at 0"
        elif k % 3 == 1:
            solver.solve(np.where(np.arange(n) % 2 == 0, -1e3, 1e3))  # alternate 0 / u
        solver.set_p(p)
        res = solver.solve(q)
        assert res.ok, res.status
        assert_kkt(p, q, res.x, 10.0)
        np.testing.assert_allclose(res.x, proxsuite_reference(p, q, 10.0), atol=1e-5)
        again = solver.solve(q)  # warm from its own answer: one solve verifies it
        assert again.iterations == 1 and np.array_equal(again.x, res.x)


def test_a_pdas_cycle_is_resolved_by_the_primal_fallback() -> None:
    cold = np.zeros(3, dtype=bool)
    _, _, _, iters, converged = pdas(CYCLING_P, CYCLING_Q, 1.0, cold, cold, max_iter=50, tol=1e-12)
    assert not converged and iters < 50  # a repeated active set, not the budget
    x, status = solve_once(CYCLING_P, CYCLING_Q, 1.0)
    assert status == "solved (primal fallback)"
    assert_kkt(CYCLING_P, CYCLING_Q, x, 1.0)
    np.testing.assert_allclose(x, brute_force(CYCLING_P, CYCLING_Q, 1.0), atol=1e-12)


@pytest.mark.parametrize("max_iter", [1, 3])
def test_an_exhausted_budget_is_reported_with_a_finite_answer(max_iter: int) -> None:
    cases = [(CYCLING_P, CYCLING_Q, 1.0), random_problem(np.random.default_rng(15), 40)]
    for p, q, u in cases:
        solver = BoxQpSolver(q.size, u, max_iter=max_iter)
        solver.set_p(p)
        res = solver.solve(q)
        assert not res.ok and res.status.startswith("max_iter")
        assert res.iterations == max_iter
        assert np.isfinite(res.x).all() and not res.x.any()


def test_non_finite_or_indefinite_inputs_fail_without_raising() -> None:
    rng = np.random.default_rng(16)
    p, q, u = random_problem(rng, 24)
    solver = BoxQpSolver(24, u, max_iter=200)
    solver.set_p(p)
    for bad in (np.nan, np.inf, -np.inf):
        q_bad = q.copy()
        q_bad[5] = bad
        res = solver.solve(q_bad)
        assert not res.ok and res.status == "non_finite_input"
        assert np.isfinite(res.x).all() and not res.x.any()
    assert solver.solve(q).ok  # and recovers
    p_nan = p.copy()
    p_nan[2, 3] = np.nan
    solver.set_p(p_nan)
    assert solver.solve(q).status == "non_finite_input"
    solver.set_p(-np.eye(24))
    res = solver.solve(q)
    assert not res.ok and res.status == "not_positive_definite" and not res.x.any()


def mpc_backend(max_iter: int = 200) -> tuple[ActiveSetBackend, CondensedModel]:
    model = CondensedModel(20, 0.01, MpcWeights(lateral_velocity=0.0), 0.03, (1, 1, 2, 4, 6, 6))
    m = np.random.default_rng(17).normal(size=(3, 4)) * 5.0
    backend = make_backend(
        model, 29.4, MpcSolverConfig(backend="active_set", max_iter=max_iter),
        model.blocks(m, np.eye(3)),
    )  # fmt: skip
    assert isinstance(backend, ActiveSetBackend)
    return backend, model


def test_backend_solves_the_condensed_problem_exactly_as_p_changes() -> None:
    backend, model = mpc_backend()
    rng = np.random.default_rng(18)
    for k in range(60):
        m = rng.normal(size=(3, 4)) * 5.0
        backend.set_hessian(*model.blocks(m, np.eye(3)))
        q = rng.normal(size=model.n_vars) * 3.0
        if k % 10 == 0:
            backend.reset_warm_start()
        res = backend.solve(q)
        assert res.ok and res.status.startswith("solved") and res.solve_s > 0.0
        assert_kkt(backend.p_dense, q, res.u, 29.4)
        ref = proxsuite_reference(backend.p_dense, q, 29.4)
        np.testing.assert_allclose(res.u, ref, atol=1e-6 * 29.4)
    bad = backend.solve(np.full(model.n_vars, np.nan))
    assert not bad.ok and bad.u.shape == (model.n_vars,) and not bad.u.any()


def test_mpc_closed_loop_with_the_active_set_backend_is_exact() -> None:
    cfg = resolve_from_checkpoint(load_stack()).mpc
    solver = msgspec.structs.replace(cfg.solver, backend="active_set")
    res = measure(msgspec.structs.replace(cfg, horizon_steps=20, solver=solver), 80, repeats=1)
    assert res["failures"] == 0
    assert res["bound_active_fraction"] > 0.5
    assert res["max_error_rel_fmax"] <= 1e-9
