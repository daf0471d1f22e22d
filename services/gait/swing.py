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


# Rows: the coefficients of h00, h10, h01, h11, s, b on the monomials 1, tau, ..., tau^5, so one
# matrix product evaluates all six basis functions (this runs for every swing foot every tick).
_BASIS = np.array(
    [
        [1.0, 0.0, -3.0, 2.0, 0.0, 0.0],  # h00
        [0.0, 1.0, -2.0, 1.0, 0.0, 0.0],  # h10
        [0.0, 0.0, 3.0, -2.0, 0.0, 0.0],  # h01
        [0.0, 0.0, -1.0, 1.0, 0.0, 0.0],  # h11
        [0.0, 0.0, 0.0, 10.0, -15.0, 6.0],  # s, the minimum-jerk blend
        [0.0, 0.0, 16.0, -32.0, 16.0, 0.0],  # b = 16 tau^2 (1 - tau)^2
    ]
).T


def _basis(tau: FloatArray) -> FloatArray:
    """(n, 6) values of h00, h10, h01, h11, s and b at ``tau`` (clipped to [0, 1])."""
    powers = np.empty((len(tau), 6))
    powers[:, 0] = 1.0
    powers[:, 1:] = np.minimum(np.maximum(tau, 0.0), 1.0)[:, None]
    np.multiply.accumulate(powers, axis=1, out=powers)  # 1, t, t^2, ..., t^5
    return np.asarray(powers @ _BASIS, dtype=np.float64)


def blend(tau: FloatArray) -> FloatArray:
    """Minimum-jerk blend s(tau) on [0, 1] (tau is clipped)."""
    return np.asarray(_basis(np.atleast_1d(tau))[:, 4].reshape(np.shape(tau)), dtype=np.float64)


def bump(tau: FloatArray) -> FloatArray:
    """Height profile b(tau) = 16 tau^2 (1 - tau)^2, 0 at both ends and 1 at tau = 1/2."""
    return np.asarray(_basis(np.atleast_1d(tau))[:, 5].reshape(np.shape(tau)), dtype=np.float64)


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
    w = _basis(tau)
    out = np.empty_like(start_m)
    out[:, :2] = (
        w[:, 0:1] * start_m[:, :2]
        + w[:, 2:3] * end_m[:, :2]
        + (w[:, 1:2] * duration_s) * start_vel_m_s
        + (w[:, 3:4] * duration_s) * end_vel_m_s
    )
    z0 = start_m[:, 2]
    out[:, 2] = z0 + (end_m[:, 2] - z0) * w[:, 4] + clearance_m * w[:, 5]
    return out
