"""Swing-foot trajectory from lift-off to touch-down, in the level yaw frame H [m, m/s].

With swing progress tau in [0, 1] (0 at lift-off, 1 at touch-down) and swing duration T::

    xy(tau) = h00 xy0 + h10 T v0 + h01 xy1 + h11 T v1        (cubic Hermite)
    z(tau)  = z0 + (z1 - z0) s(tau) + h b(tau)
    s(tau)  = 10 tau^3 - 15 tau^4 + 6 tau^5                  (minimum-jerk blend)
    b(tau)  = 16 tau^2 (1 - tau)^2

``v0`` and ``v1`` are the horizontal foot velocities relative to the body at lift-off and
touch-down; the gait passes the stance feet's velocity (the ground moving backward under the
body), so the foot leaves and meets the ground without a velocity jump or a scuff. b peaks at 1
for tau = 1/2, so ``h`` is the apex above the straight lift-off/touch-down line; b, b', s' vanish
at both ends, so the vertical velocity is zero at both contacts.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


def blend(tau: FloatArray) -> FloatArray:
    """Minimum-jerk blend s(tau) on [0, 1] (tau is clipped)."""
    t = np.minimum(np.maximum(tau, 0.0), 1.0)
    return np.asarray(t**3 * (10.0 + t * (-15.0 + 6.0 * t)), dtype=np.float64)


def bump(tau: FloatArray) -> FloatArray:
    """Height profile b(tau) = 16 tau^2 (1 - tau)^2, 0 at both ends and 1 at tau = 1/2."""
    t = np.minimum(np.maximum(tau, 0.0), 1.0)
    return np.asarray(16.0 * t**2 * (1.0 - t) ** 2, dtype=np.float64)


def swing_positions(
    start_m: FloatArray,
    end_m: FloatArray,
    tau: FloatArray,
    clearance_m: float,
    *,
    start_vel_m_s: FloatArray,
    end_vel_m_s: FloatArray,
    duration_s: float,
) -> FloatArray:
    """(n, 3) swing-foot positions between ``start_m`` and ``end_m`` (n, 3) at progress ``tau``.

    ``start_vel_m_s`` and ``end_vel_m_s`` (n, 2) are the horizontal velocities at the ends,
    ``duration_s`` the swing duration T (it scales them into the unit-time curve).
    """
    t = np.minimum(np.maximum(tau, 0.0), 1.0)[:, None]
    t2, t3 = t * t, t * t * t
    h00 = 2.0 * t3 - 3.0 * t2 + 1.0
    h10 = t3 - 2.0 * t2 + t
    h01 = -2.0 * t3 + 3.0 * t2
    h11 = t3 - t2
    out = np.empty_like(start_m)
    out[:, :2] = (
        h00 * start_m[:, :2]
        + h10 * duration_s * start_vel_m_s
        + h01 * end_m[:, :2]
        + h11 * duration_s * end_vel_m_s
    )
    out[:, 2] = start_m[:, 2] + (end_m[:, 2] - start_m[:, 2]) * blend(tau) + clearance_m * bump(tau)
    return np.asarray(out, dtype=np.float64)
