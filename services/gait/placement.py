"""Raibert foot placement and the stance posture (height) correction of the paper.

Everything is per foot (scalars; the gait loops over its legs in ``shared.layout.LEGS`` order,
which at four legs is faster than numpy calls), horizontal quantities in the body's yaw
frame (x forward, y left; pitch and roll are small, so body-frame xy is used for both), in
metres, seconds and radians.

Raibert placement (paper eq. 1), for the touch-down point of a swing foot::

    p_d = p_ref + v T / 2 + k (v - v_d)

with ``v`` the measured and ``v_d`` the desired horizontal velocity of the leg's hip (the base
velocity plus the yaw-rate term ``omega_z x p_ref``). ``T`` is the STANCE duration by default
(Raibert's neutral point: a foot placed ``v T_stance / 2`` ahead is under the hip at mid-stance
and as far behind at lift-off). The paper calls T "the gait period"; with a 0.5 duty factor that
places the foot a full stance length ahead, and is selectable with ``raibert_horizon: period``.

Posture correction (paper eqs. 2-4), added to each foot's z target in B::

    dz_i = p_i^T K_ori e,  p_i = (x_i, y_i),  e = (pitch, roll),  K_ori = diag(-k_pitch, k_roll)

Signs (Euler Z-Y-X, shared.messages): pitch > 0 is nose DOWN, roll > 0 is left side UP. A level
body needs the low side's legs longer and the high side's legs shorter: nose down -> front feet
(x > 0) go down in B (dz < 0), hence the minus on k_pitch; left up -> left feet (y > 0) go up in
B (dz > 0). Both configured gains are non-negative "levelling strengths".
"""

from __future__ import annotations

Vec2 = tuple[float, float]


def hip_velocity(vx: float, vy: float, yaw_rate_rad_s: float, px: float, py: float) -> Vec2:
    """Horizontal velocity of the point (px, py): ``v + omega_z x p`` [m/s]."""
    return vx - yaw_rate_rad_s * py, vy + yaw_rate_rad_s * px


def raibert_placement(
    p_ref_xy: Vec2,
    v_xy: Vec2,
    v_des_xy: Vec2,
    *,
    horizon_s: float,
    gain_s: float,
    max_step_m: float,
) -> Vec2:
    """Touch-down point ``p_ref + v T/2 + k (v - v_d)`` of one foot, offset clipped to +-max_step_m.

    Args:
        p_ref_xy: reference foot position [m].
        v_xy: measured hip velocity [m/s].
        v_des_xy: desired hip velocity [m/s].
        horizon_s: T [s] (stance duration or period, see the module docstring).
        gain_s: k [s], the velocity-error feedback gain.
        max_step_m: per-axis bound on ``p_d - p_ref`` [m].
    """
    k_v = 0.5 * horizon_s + gain_s
    ox = min(max(k_v * v_xy[0] - gain_s * v_des_xy[0], -max_step_m), max_step_m)
    oy = min(max(k_v * v_xy[1] - gain_s * v_des_xy[1], -max_step_m), max_step_m)
    return p_ref_xy[0] + ox, p_ref_xy[1] + oy


def posture_dz(
    p_xy: Vec2 | list[float],
    pitch_rad: float,
    roll_rad: float,
    *,
    k_pitch: float,
    k_roll: float,
    max_dz_m: float,
) -> float:
    """One foot's z correction in B [m]: ``p^T diag(-k_pitch, k_roll) (pitch, roll)``, clipped.

    ``p_xy`` is the foot's horizontal position in B [m] (extra entries are ignored); gains are
    in 1/rad.
    """
    dz = p_xy[0] * (-k_pitch * pitch_rad) + p_xy[1] * (k_roll * roll_rad)
    return min(max(dz, -max_dz_m), max_dz_m)


def posture_targets(
    feet: list[list[float]],
    pitch_rad: float,
    roll_rad: float,
    *,
    k_pitch: float,
    k_roll: float,
    max_dz_m: float,
) -> list[list[float]]:
    """The feet (4 x [x, y, z], B) with :func:`posture_dz` added to each z, as new lists."""
    kp, kr, lo = -k_pitch * pitch_rad, k_roll * roll_rad, -max_dz_m
    out = []
    for x, y, z in feet:
        dz = x * kp + y * kr
        # min(max(dz, lo), max_dz_m), with the in-range case (which it returns as is) first
        out.append([x, y, z + (dz if lo <= dz <= max_dz_m else min(max(dz, lo), max_dz_m))])
    return out
