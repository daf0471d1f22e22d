"""Attitude frames: the flight controller's NED / FRD to the stack's world W / body B.

MAVLink ATTITUDE gives roll φ, pitch θ, yaw ψ of the FC board's FRD frame (x forward, y right,
z down) relative to NED, as R_ned_frd = Rz(ψ) Ry(θ) Rx(φ), and body rates (p, q, r) in FRD.
The stack uses z up (shared.messages): flipping y and z on both sides (conjugation by
Rx(π)) gives R = Rz(-ψ) Ry(-θ) Rx(φ), rates (p, -q, -r), accelerations (x, -y, -z). The world
is then turned about z by the first yaw seen, so W's x axis is the heading at start
(DESIGN.md: "World frame: z up, x forward at start").

The board may be mounted rotated on the base: ``imu_mount_rpy_rad`` is the FC board's FLU
frame F relative to the base frame B (R_BF), so R_WB = R_WF R_BF^T and ω_B = R_BF ω_F.
Euler angles everywhere are (roll, pitch, yaw), intrinsic Z-Y-X; quaternions (x, y, z, w).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
_FLIP = np.array([1.0, -1.0, -1.0])  # FRD <-> FLU, NED <-> NWU (vectors)


def rpy_to_matrix(rpy: npt.ArrayLike) -> FloatArray:
    """R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = (float(v) for v in np.asarray(rpy, dtype=np.float64))
    cr, sr, cp, sp, cy, sy = (
        math.cos(r),
        math.sin(r),
        math.cos(p),
        math.sin(p),
        math.cos(y),
        math.sin(y),
    )
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def matrix_to_rpy(m: FloatArray) -> FloatArray:
    """Inverse of :func:`rpy_to_matrix` (pitch in [-π/2, π/2])."""
    pitch = math.asin(max(-1.0, min(1.0, -float(m[2, 0]))))
    roll = math.atan2(float(m[2, 1]), float(m[2, 2]))
    yaw = math.atan2(float(m[1, 0]), float(m[0, 0]))
    return np.array([roll, pitch, yaw])


def rpy_to_quat_xyzw(rpy: npt.ArrayLike) -> FloatArray:
    """Quaternion (x, y, z, w) of Rz(yaw) Ry(pitch) Rx(roll), w >= 0."""
    r, p, y = (0.5 * float(v) for v in np.asarray(rpy, dtype=np.float64))
    cr, sr, cp, sp, cy, sy = (
        math.cos(r),
        math.sin(r),
        math.cos(p),
        math.sin(p),
        math.cos(y),
        math.sin(y),
    )
    q = np.array(
        [
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
            cr * cp * cy + sr * sp * sy,
        ]
    )
    return q if q[3] >= 0 else -q


def wrap_angle(a: float) -> float:
    """Angle in [-π, π)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


class FcFrames:
    """Converts FC attitude, rates and accelerations to the stack's frames (and back)."""

    def __init__(self, mount_rpy_rad: tuple[float, float, float]) -> None:
        """``mount_rpy_rad``: the FC board's FLU frame relative to the base frame."""
        self._r_bf = rpy_to_matrix(mount_rpy_rad)
        self.yaw0_rad: float | None = None  # FC yaw (NED) of the first sample: W's x axis

    def body_attitude(
        self, fc_rpy_rad: npt.ArrayLike, fc_rates_rad_s: npt.ArrayLike
    ) -> tuple[FloatArray, FloatArray]:
        """(base rpy in W, base angular velocity in B) from ATTITUDE's angles and rates."""
        roll, pitch, yaw = (float(v) for v in np.asarray(fc_rpy_rad, dtype=np.float64))
        if self.yaw0_rad is None:
            self.yaw0_rad = yaw
        r_wf = rpy_to_matrix((roll, -pitch, wrap_angle(self.yaw0_rad - yaw)))
        rpy = matrix_to_rpy(r_wf @ self._r_bf.T)
        omega = self._r_bf @ (_FLIP * np.asarray(fc_rates_rad_s, dtype=np.float64))
        return rpy, omega

    def body_specific_force(self, fc_acc_m_s2: npt.ArrayLike) -> FloatArray:
        """Accelerometer reading (specific force, FRD) in the base frame B."""
        return np.asarray(self._r_bf @ (_FLIP * np.asarray(fc_acc_m_s2)), dtype=np.float64)

    def fc_attitude(
        self, rpy_rad: npt.ArrayLike, omega_body_rad_s: npt.ArrayLike, yaw0_rad: float = 0.0
    ) -> tuple[FloatArray, FloatArray]:
        """Inverse of :meth:`body_attitude` for a given ``yaw0_rad`` (the FC emulator)."""
        r_wf = rpy_to_matrix(rpy_rad) @ self._r_bf
        roll, pitch_flu, yaw_flu = matrix_to_rpy(r_wf)
        fc_rpy = np.array([roll, -pitch_flu, wrap_angle(yaw0_rad - yaw_flu)])
        fc_rates = _FLIP * (self._r_bf.T @ np.asarray(omega_body_rad_s, dtype=np.float64))
        return fc_rpy, np.asarray(fc_rates, dtype=np.float64)

    def fc_specific_force(self, f_body_m_s2: npt.ArrayLike) -> FloatArray:
        """Inverse of :meth:`body_specific_force` (the FC emulator)."""
        return np.asarray(_FLIP * (self._r_bf.T @ np.asarray(f_body_m_s2)), dtype=np.float64)
