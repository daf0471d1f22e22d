"""Exact active-set solver for the MPC's box QP: min ½vᵀPv + qᵀv s.t. 0 ≤ v ≤ u, P ≻ 0.

What. The optimum of a strictly convex box QP is fixed by its active set: with L (at 0) and U
(at u) known, the free entries F solve the linear system P_FF v_F = -(q_F + P_FU u). Two
active-set methods work on that system:

1. Primal-dual active set (PDAS; Hintermüller, Ito & Kunisch 2002, the semismooth Newton
   method for box constraints, as in ``services.mpc.refine``). Pin L and U, solve the free
   block (one Cholesky), compute the gradient g = Pv + q and check KKT: free entries inside
   [0, u] (stationarity g_F = 0 holds by construction), g ≥ 0 on L, g ≤ 0 on U. Every
   violation is moved at once: a free entry below 0 (above u) joins L (U), a bound entry whose
   gradient pulls into the box is freed. It starts from the previous solve's active set
   (the MPC's problems change little between periods, so it usually ends in 1-2 solves) or,
   cold, from everything free (its first iterate is the unconstrained minimiser, the next set
   that of the clipped unconstrained solution).
2. Primal active set (the textbook method, Nocedal & Wright §16.5). PDAS converges for
   M-matrices but may cycle for a general P ≻ 0 (Ben Gharbia & Gilbert 2012; the MPC's P is
   not an M-matrix: with random q, 0.3-17 % of cold solves needed the fallback depending on
   q's scale; none in the bench's closed loop). When it revisits an active set, or after
   ``pdas_iter`` solves, this monotone fallback takes over from the clipped last iterate: step
   towards the minimiser of the current face, stop at the first bound that blocks and pin it;
   at a face minimiser, free the bound entry whose multiplier has the wrong sign the most. The
   cost never increases and strictly decreases between face minimisers, so none is visited
   twice and it ends in finitely many steps for any q (barring degenerate ties; ``max_iter``
   bounds it anyway).

Both end only on a verified KKT point, so the answer is the exact optimum up to rounding.
Multiplier signs are tested with a tolerance of ``DUAL_RTOL`` times the gradient's scale
(‖q‖∞ + u‖P‖∞), and PDAS counts a free entry within ``PRIMAL_RTOL``·u of a bound as on it, so
a zero multiplier lost in rounding (a degenerate bound) cannot flip an entry back and forth. Failures are values, never exceptions: non-finite q or P, a P_FF that is not
positive definite, or no KKT point within ``max_iter`` solves give ``ok=False`` and x = 0.

Why this way. n is 24-80, so a dense Cholesky of the free block costs ~2 µs through LAPACK's
``dposv`` (scipy's thin wrapper; ``np.linalg.solve`` costs ~8 µs of call overhead at this size).
The per-iteration work is about 25 whole-array numpy operations, no per-entry Python loops;
P's scale and finiteness are computed once per ``set_p``, not per solve.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import cast

import numpy as np
import numpy.typing as npt
from scipy.linalg import lapack

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

DUAL_RTOL = 1e-9
PRIMAL_RTOL = 1e-12
_dposv = lapack.dposv


@dataclass(frozen=True, slots=True)
class BoxQpOutcome:
    """x (zeros unless ok), whether it is a verified optimum, why not, and the linear solves."""

    x: FloatArray
    ok: bool
    status: str
    iterations: int


def face_minimiser(
    p: FloatArray, q: FloatArray, upper: float, at_lo: BoolArray, at_hi: BoolArray
) -> FloatArray | None:
    """v = 0 on ``at_lo``, ``upper`` on ``at_hi``, the exact minimiser on the rest (None: the
    free block is not positive definite)."""
    x = cast(FloatArray, at_hi * upper)
    free = np.flatnonzero(~(at_lo | at_hi))
    if free.size:
        rows = p.take(free, 0)  # take: half the cost of fancy indexing at this size
        rhs = rows @ x  # x is zero on the free entries here
        rhs += q.take(free)
        np.negative(rhs, out=rhs)
        # P_FF is a fresh symmetric C array: its transpose is Fortran order (no copy). The
        # arguments are (a, b, lower, overwrite_a, overwrite_b); keywords cost 0.6 µs more.
        _, xf, info = _dposv(rows.take(free, 1).T, rhs, 0, 1, 1)
        if info != 0:
            return None
        x[free] = xf
    return x


def pdas(
    p: FloatArray,
    q: FloatArray,
    upper: float,
    at_lo: BoolArray,
    at_hi: BoolArray,
    *,
    max_iter: int,
    tol: float,
) -> tuple[FloatArray | None, BoolArray, BoolArray, int, bool]:
    """Primal-dual active set from (``at_lo``, ``at_hi``): (x, lo, hi, solves, converged).

    Not converged: x is the last iterate (None if a free block was not positive definite),
    stopped at ``max_iter`` solves or on a repeated active set (cycling).
    """
    lo, hi = at_lo, at_hi
    seen: set[bytes] = set()
    x: FloatArray | None = None
    # One test for every KKT condition (Hintermüller-Ito-Kunisch): y = x - c·g with c = eps/tol
    # is ≤ eps exactly where the entry belongs at 0 (at 0: g ≥ -tol; free: x ≤ eps) and
    # ≥ u - eps where it belongs at u; |g| ≤ ‖q‖∞ + u‖P‖∞ keeps c·|g| ≪ u, so an entry at one
    # bound is freed rather than sent to the other. Converged: the sets reproduce themselves.
    eps = PRIMAL_RTOL * upper
    neg_c, hi_min = -eps / tol, upper - eps
    for it in range(1, max_iter + 1):
        x = face_minimiser(p, q, upper, lo, hi)
        if x is None:
            return None, lo, hi, it, False
        y = p @ x
        y += q  # the gradient g
        y *= neg_c
        y += x
        new_lo, new_hi = y <= eps, y >= hi_min
        if not ((new_lo ^ lo) | (new_hi ^ hi)).any():
            return x, lo, hi, it, True
        lo, hi = new_lo, new_hi
        key = lo.tobytes() + hi.tobytes()
        if key in seen:
            return x, lo, hi, it, False
        seen.add(key)
    return x, lo, hi, max_iter, False


def primal_active_set(
    p: FloatArray, q: FloatArray, upper: float, x0: FloatArray, *, max_iter: int, tol: float
) -> tuple[FloatArray | None, BoolArray, BoolArray, int, bool]:
    """Monotone primal active set from the feasible ``x0``: (x, lo, hi, solves, converged)."""
    x = np.clip(x0, 0.0, upper)
    lo, hi = x <= 0.0, x >= upper
    x[lo], x[hi] = 0.0, upper
    for it in range(1, max_iter + 1):
        xs = face_minimiser(p, q, upper, lo, hi)
        if xs is None:
            return None, lo, hi, it, False
        d = xs - x  # zero on the pinned entries
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(d < 0.0, -x / d, np.where(d > 0.0, (upper - x) / d, np.inf))
        j = int(np.argmin(ratio))
        alpha = float(ratio[j])
        if alpha >= 1.0:  # the face minimiser is feasible: check the multipliers
            x = xs
            g = p @ x
            g += q
            viol = np.where(lo, -g, np.where(hi, g, 0.0))
            k = int(np.argmax(viol))
            if viol[k] <= tol:
                return x, lo, hi, it, True
            lo[k] = hi[k] = False
        else:  # step to the first blocking bound and pin it
            x += alpha * d
            up = bool(d[j] > 0.0)
            lo |= x <= 0.0
            hi |= x >= upper
            lo[j], hi[j] = not up, up
            x[lo], x[hi] = 0.0, upper
    return x, lo, hi, max_iter, False


class BoxQpSolver:
    """P, the bound and the warm-start active set of one box QP, re-solved for new q."""

    def __init__(self, n: int, upper: float, *, max_iter: int, pdas_iter: int = 20) -> None:
        """``max_iter`` bounds the linear solves of one ``solve``; PDAS gets ``pdas_iter`` of them."""
        self.n, self.upper = n, float(upper)
        self.max_iter, self.pdas_iter = max_iter, pdas_iter
        self._p = np.eye(n)
        self._p_scale, self._p_finite = 1.0, True
        self.reset()

    def set_p(self, p: FloatArray) -> None:
        """Use this P (symmetric positive definite, n×n) from the next ``solve`` on."""
        self._p = np.ascontiguousarray(p, dtype=np.float64)
        self._p_finite = bool(np.isfinite(self._p).all())
        self._p_scale = float(np.abs(self._p).sum(axis=1).max()) if self._p_finite else 0.0

    def reset(self) -> None:
        """Forget the warm start: the next solve starts with every entry free."""
        self._lo = np.zeros(self.n, dtype=bool)
        self._hi = np.zeros(self.n, dtype=bool)

    def solve(self, q: FloatArray) -> BoxQpOutcome:
        """The exact minimiser for gradient ``q``; warm-started, then kept for the next solve."""
        q_max = float(np.abs(q).max())  # NaN propagates
        if not (math.isfinite(q_max) and self._p_finite):
            return self._failed("non_finite_input", 0)
        p, u = self._p, self.upper
        tol = DUAL_RTOL * (q_max + u * self._p_scale)
        budget = min(self.pdas_iter, self.max_iter)
        x, lo, hi, iters, done = pdas(p, q, u, self._lo, self._hi, max_iter=budget, tol=tol)
        status = "solved"
        if not done and x is not None and iters < self.max_iter:
            x, lo, hi, more, done = primal_active_set(
                p, q, u, x, max_iter=self.max_iter - iters, tol=tol
            )
            iters += more
            status = "solved (primal fallback)"
        if x is None:
            return self._failed("not_positive_definite", iters)
        if not done:
            return self._failed(f"max_iter ({iters} solves)", iters)
        self._lo, self._hi = lo, hi
        # PDAS ends with every entry in [0, u]; the fallback's last full step may round past.
        return BoxQpOutcome(x if status == "solved" else np.clip(x, 0.0, u), True, status, iters)

    def _failed(self, status: str, iters: int) -> BoxQpOutcome:
        """x = 0, ``ok=False``; the next solve starts cold."""
        self.reset()
        return BoxQpOutcome(np.zeros(self.n), False, status, iters)
