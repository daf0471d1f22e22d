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

from collections.abc import Sequence


def _basis(tau: float) -> tuple[float, float, float, float, float, float]:
    """h00, h10, h01, h11, s and b at ``tau`` (clipped to [0, 1])."""
    t = min(max(tau, 0.0), 1.0)
    t2 = t * t
    t3 = t2 * t
    t4 = t3 * t
    return (
        1.0 - 3.0 * t2 + 2.0 * t3,
        t - 2.0 * t2 + t3,
        3.0 * t2 - 2.0 * t3,
        t3 - t2,
        10.0 * t3 - 15.0 * t4 + 6.0 * t4 * t,  # s, the minimum-jerk blend
        16.0 * t2 - 32.0 * t3 + 16.0 * t4,  # b = 16 t^2 (1 - t)^2
    )


def blend(tau: float) -> float:
    """Minimum-jerk blend s(tau) on [0, 1] (tau is clipped)."""
    return _basis(tau)[4]


def bump(tau: float) -> float:
    """Height profile b(tau) = 16 tau^2 (1 - tau)^2, 0 at both ends and 1 at tau = 1/2."""
    return _basis(tau)[5]


def swing_position(
    start_m: Sequence[float],
    end_m: Sequence[float],
    tau: float,
    clearance_m: float,
    *,
    start_vel_m_s: Sequence[float],
    end_vel_m_s: Sequence[float],
    duration_s: float,
) -> list[float]:
    """One swing foot's position (x, y, z) between ``start_m`` and ``end_m`` at progress ``tau``.

    ``start_vel_m_s`` and ``end_vel_m_s`` are the horizontal velocities (x, y) at the ends,
    ``duration_s`` the swing duration T (it scales them into the unit-time curve).
    """
    h00, h10, h01, h11, s, b = _basis(tau)
    k0, k1 = h10 * duration_s, h11 * duration_s
    z0 = start_m[2]
    return [
        h00 * start_m[0] + h01 * end_m[0] + k0 * start_vel_m_s[0] + k1 * end_vel_m_s[0],
        h00 * start_m[1] + h01 * end_m[1] + k0 * start_vel_m_s[1] + k1 * end_vel_m_s[1],
        z0 + (end_m[2] - z0) * s + clearance_m * b,
    ]
