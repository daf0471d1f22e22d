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

import numpy as np
import numpy.typing as npt

from shared.rotations import matrix_to_rpy, rpy_to_matrix, wrap_angle

FloatArray = npt.NDArray[np.float64]
_FLIP = np.array([1.0, -1.0, -1.0])  # FRD <-> FLU, NED <-> NWU (vectors)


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
