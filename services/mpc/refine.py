"""Exact finish for a box-constrained QP: fix the active set, solve the rest, check KKT.

min ½vᵀPv + qᵀv s.t. 0 ≤ v ≤ u (P ≻ 0). ADMM (OSQP) reaches the neighbourhood of the optimum
in a few iterations but its tail converges slowly; the optimum itself is determined by its
active set. ``refine`` guesses it from an approximate solution (entries within ``tol`` of a
bound), solves the equality-constrained problem on the free entries exactly, and verifies the
KKT conditions: free entries inside the box, gradient ≥ 0 at the lower and ≤ 0 at the upper
bound. A violated condition moves that entry between the sets (a primal-dual active-set step)
and it tries again, up to ``rounds`` times. Success returns the exact optimum (for THIS P and q,
whatever approximation produced the guess); failure returns the input unchanged. This is OSQP's
"polish" idea, done here because OSQP's own polish prints to stdout even with verbose off.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


def refine(
    p: FloatArray, q: FloatArray, v: FloatArray, upper: float, *, rounds: int = 3, tol: float = 1e-4
) -> tuple[FloatArray, bool]:
    """(exact optimum, True) or (``v``, False); ``tol`` relative to ``upper`` picks the bounds."""
    at_lo = v <= tol * upper
    at_hi = v >= (1.0 - tol) * upper
    for _ in range(rounds):
        x = np.where(at_hi, upper, 0.0)
        free = np.flatnonzero(~(at_lo | at_hi))
        if free.size:
            rhs = p[free] @ x + q[free]  # x is zero on the free entries here
            try:
                x[free] = np.linalg.solve(p[free[:, None], free], -rhs)
            except np.linalg.LinAlgError:
                return v, False
        grad = p @ x + q
        wrong_lo = at_lo & (grad < 0.0)
        wrong_hi = at_hi & (grad > 0.0)
        below, above = x < 0.0, x > upper  # only free entries can be outside the box
        if not (wrong_lo | wrong_hi | below | above).any():
            return x, True
        at_lo = (at_lo & ~wrong_lo) | below
        at_hi = (at_hi & ~wrong_hi) | above
    return v, False
