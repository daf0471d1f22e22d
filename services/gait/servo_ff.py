"""Feedforward through the position servos: the target offset that makes a PD servo track.

The plant's servos apply ``tau = kp (q_cmd - q) - kd qdot`` (shared.config.robot.ServoParams).
Commanding the kinematic target ``q_des`` alone leaves a steady error ``tau_load / kp``: with
the Husky-beta gains (35/45 N·m/rad) a stance leg carrying half the robot sags ~0.08 rad at the
knee, and the legs then cannot carry the body at the commanded speed. So the command is

    q_cmd = q_des + (tau_ff + kd qdot_des) / kp,   tau_ff = g(q_des) - sum_i J_i^T F_i

which makes the servo torque equal ``tau_ff`` when the joint follows ``q_des`` exactly.
``g`` is the legs' own gravity torque (Pinocchio, base fixed at the identity so gravity is along
-z of B), ``F_i`` the expected ground reaction on stance foot i in B (the robot's weight along
+z, shared between stance feet by a load weight that ramps in after touch-down and out before
lift-off, so the command has no step at contact changes), ``J_i`` the foot Jacobian [m/rad],
and ``qdot_des`` the finite-difference velocity of ``q_des`` between ticks [rad/s].
The offset is capped per joint and the command kept within the joint limits.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from services.gait.ik import LegIK
from shared.config.robot import ServoParams
from shared.layout import JOINTS_PER_LEG, N_LEGS

FloatArray = npt.NDArray[np.float64]
_NJ = len(JOINTS_PER_LEG)


def load_weights(phases: FloatArray, stance: FloatArray, duty: float, ramp: float) -> FloatArray:
    """(4,) load share weights in [0, 1]: 1 mid-stance, ramping over ``ramp`` of the cycle.

    ``phases`` are per-leg phases (stance in [0, duty)); ``stance`` the stance flags as 0/1.
    ``ramp`` <= 0 gives plain 0/1 weights.
    """
    if ramp <= 0.0:
        return np.asarray(stance, dtype=np.float64)
    up = np.clip(phases / ramp, 0.0, 1.0)
    down = np.clip((duty - phases) / ramp, 0.0, 1.0)
    w = np.minimum(up, down) * stance
    return np.asarray(0.5 - 0.5 * np.cos(np.pi * w), dtype=np.float64)


def vertical_loads(
    feet_xy: FloatArray, weights: FloatArray, com_x_m: float, total_n: float
) -> FloatArray:
    """(4,) vertical ground reactions [N] carrying ``total_n`` with the pitch moment balanced.

    The weighted minimum-norm split ``f = W A^T (A W A^T)^-1 b`` of ``sum f = total_n`` and
    ``sum f x = total_n com_x`` over the feet with weight > 0 (feet xy in B [m]). Roll cannot be
    balanced on a diagonal pair, so only the sagittal moment is; negative shares are clipped.
    """
    a = np.vstack((np.ones(N_LEGS), feet_xy[:, 0]))
    b = np.array([total_n, total_n * com_x_m])
    awa = (a * weights) @ a.T + 1e-9 * np.eye(2)
    f = weights * (a.T @ np.linalg.solve(awa, b))
    f = np.clip(f, 0.0, None)
    total = float(f.sum())
    return np.asarray(f * (total_n / total) if total > 0.0 else f, dtype=np.float64)


class ServoFeedforward:
    """Computes ``q_cmd`` from ``q_des`` for the servo gains of :class:`ServoParams`."""

    def __init__(
        self,
        ik: LegIK,
        servo: ServoParams,
        weight_n: float,
        com_x_m: float,
        max_offset_rad: float,
    ) -> None:
        self._ik = ik
        self._kp = np.asarray(servo.kp_nm_per_rad(), dtype=np.float64)
        self._kd = np.asarray(servo.kd_nm_s_per_rad(), dtype=np.float64)
        self._weight_n = weight_n
        self._com_x_m = com_x_m
        self._max_offset = max_offset_rad
        self._q_prev: FloatArray | None = None

    def reset(self) -> None:
        """Forget the previous target (no velocity term on the next call)."""
        self._q_prev = None

    def command(
        self, q_des: FloatArray, feet_xy: FloatArray, load: FloatArray, dt_s: float
    ) -> FloatArray:
        """(12,) servo targets for kinematic targets ``q_des`` (12,).

        ``feet_xy`` (4, 2) are the feet in B [m], ``load`` (4,) the load weights.
        """
        qdot = np.zeros_like(q_des)
        if self._q_prev is not None and dt_s > 0.0:
            qdot = (q_des - self._q_prev) / dt_s
        self._q_prev = q_des.copy()
        jac = self._ik.jacobians(q_des)
        force_z = vertical_loads(feet_xy, load, self._com_x_m, self._weight_n)  # +z of B
        tau = self._ik.leg_gravity(q_des) - (jac[:, 2, :] * force_z[:, None]).reshape(-1)
        offset = np.clip((tau + self._kd * qdot) / self._kp, -self._max_offset, self._max_offset)
        lower = self._ik.lower.reshape(-1)
        upper = self._ik.upper.reshape(-1)
        return np.asarray(np.clip(q_des + offset, lower, upper), dtype=np.float64)
