"""Swing-foot trajectory from lift-off to touch-down, in the body frame B [m].

With swing progress tau in [0, 1] (0 at lift-off, 1 at touch-down)::

    s(tau)   = 10 tau^3 - 15 tau^4 + 6 tau^5          (minimum-jerk blend: s' = s'' = 0 at 0 and 1)
    xy(tau)  = xy0 + (xy1 - xy0) s(tau)
    z(tau)   = z0 + (z1 - z0) s(tau) + h b(tau),  b(tau) = 16 tau^2 (1 - tau)^2

b peaks at 1 for tau = 1/2, so ``h`` is the apex above the straight lift-off/touch-down line;
b and b' vanish at both ends, so the foot leaves and meets the ground with zero velocity
relative to the body: no jump in position or velocity at either phase boundary.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


def blend(tau: FloatArray) -> FloatArray:
    """Minimum-jerk blend s(tau) on [0, 1] (tau is clipped)."""
    t = np.clip(tau, 0.0, 1.0)
    return np.asarray(t**3 * (10.0 + t * (-15.0 + 6.0 * t)), dtype=np.float64)


def bump(tau: FloatArray) -> FloatArray:
    """Height profile b(tau) = 16 tau^2 (1 - tau)^2, 0 at both ends and 1 at tau = 1/2."""
    t = np.clip(tau, 0.0, 1.0)
    return np.asarray(16.0 * t**2 * (1.0 - t) ** 2, dtype=np.float64)


def swing_positions(
    start_m: FloatArray, end_m: FloatArray, tau: FloatArray, clearance_m: float
) -> FloatArray:
    """(n, 3) swing-foot positions between ``start_m`` and ``end_m`` (n, 3) at progress ``tau``."""
    s = blend(tau)[:, None]
    out = start_m + (end_m - start_m) * s
    out[:, 2] += clearance_m * bump(tau)
    return np.asarray(out, dtype=np.float64)
