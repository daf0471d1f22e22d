"""Raibert foot placement and the stance posture (height) correction of the paper.

Everything is per leg in ``shared.layout.LEGS`` order, horizontal quantities in the body's yaw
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

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
_Z_CROSS = np.array([[0.0, 1.0], [-1.0, 0.0]])  # (x, y) @ _Z_CROSS = (-y, x) = z x (x, y)


def tilt_matrix(roll_rad: float, pitch_rad: float) -> FloatArray:
    """(3, 3) rotation ``Ry(pitch) Rx(roll)`` taking B vectors into the yaw frame H.

    H shares B's origin and heading but is level (z along gravity up); with Z-Y-X Euler angles
    ``R_WB = Rz(yaw) Ry(pitch) Rx(roll)``, so ``p_H = tilt @ p_B`` and ``p_B = tilt.T @ p_H``.
    """
    cr, sr = np.cos(roll_rad), np.sin(roll_rad)
    cp, sp = np.cos(pitch_rad), np.sin(pitch_rad)
    return np.array(
        [[cp, sp * sr, sp * cr], [0.0, cr, -sr], [-sp, cp * sr, cp * cr]], dtype=np.float64
    )


def hip_velocities(v_xy: FloatArray, yaw_rate_rad_s: float, p_ref_xy: FloatArray) -> FloatArray:
    """(4, 2) horizontal velocity of each reference point: ``v + omega_z x p_ref`` [m/s]."""
    return np.asarray(v_xy + yaw_rate_rad_s * (p_ref_xy @ _Z_CROSS), dtype=np.float64)


def raibert_placement(
    p_ref_xy: FloatArray,
    v_xy: FloatArray,
    v_des_xy: FloatArray,
    *,
    horizon_s: float,
    gain_s: float,
    max_step_m: float,
) -> FloatArray:
    """(4, 2) touch-down points ``p_ref + v T/2 + k (v - v_d)``, offset clipped to +-max_step_m.

    Args:
        p_ref_xy: (4, 2) reference foot positions [m].
        v_xy: (4, 2) or (2,) measured hip velocity [m/s].
        v_des_xy: (4, 2) or (2,) desired hip velocity [m/s].
        horizon_s: T [s] (stance duration or period, see the module docstring).
        gain_s: k [s], the velocity-error feedback gain.
        max_step_m: per-axis bound on ``p_d - p_ref`` [m].
    """
    offset = (0.5 * horizon_s + gain_s) * v_xy - gain_s * v_des_xy
    return np.asarray(p_ref_xy + np.minimum(np.maximum(offset, -max_step_m), max_step_m))


def posture_dz(
    p_xy: FloatArray,
    pitch_rad: float,
    roll_rad: float,
    *,
    k_pitch: float,
    k_roll: float,
    max_dz_m: float,
) -> FloatArray:
    """(4,) foot z corrections in B [m]: ``p_i^T diag(-k_pitch, k_roll) (pitch, roll)``, clipped.

    ``p_xy`` (4, 2) are the feet's horizontal positions in B [m]; gains are in 1/rad.
    """
    gain = np.array([-k_pitch, k_roll], dtype=np.float64)
    e = np.array([pitch_rad, roll_rad], dtype=np.float64)
    dz = p_xy @ (gain * e)
    return np.asarray(np.minimum(np.maximum(dz, -max_dz_m), max_dz_m), dtype=np.float64)
