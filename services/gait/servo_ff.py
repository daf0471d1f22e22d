"""Feedforward through the position servos: the target offset that makes a PD servo track.

The plant's servos apply ``tau = kp (q_cmd - q) - kd qdot`` (shared.config.robot.ServoParams).
Commanding the kinematic target ``q_des`` alone leaves a steady error ``tau_load / kp``: with
the Husky-beta gains (35/45 N·m/rad) a stance leg carrying half the robot sags ~0.08 rad at the
knee, and the legs then cannot carry the body at the commanded speed. So the command is

    q_cmd = q_des + (tau_ff + kd qdot_des) / kp,   tau_ff = g(q_des) - sum_i J_i^T F_i

which makes the servo torque equal ``tau_ff`` when the joint follows ``q_des`` exactly.
``g`` is the legs' own gravity torque (Pinocchio, base fixed at the identity so gravity is along
-z of B), ``F_i`` the expected ground reaction on stance foot i in B: the robot's weight along
+z split between the loaded feet by per-leg weights that rise from 0 after touch-down and fall
to 0 before lift-off (:class:`LoadRamp`, :meth:`ServoFeedforward.command`), so the command has
no step at a contact change (around one, the feedforward carries less than the weight and the
servos' feedback the rest). ``J_i`` is the foot Jacobian [m/rad],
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


def ramp_targets(phases: FloatArray, duty: float, ramp: float) -> FloatArray:
    """(4,) where each leg's load weight is heading: 1 in stance until ``ramp`` (a fraction of
    the cycle) before lift-off, 0 from then on and through the swing."""
    return np.asarray(phases < duty - ramp, dtype=np.float64)


class LoadRamp:
    """Per-leg feedforward load weights in [0, 1], moved toward targets at a bounded rate.

    With the rate ``1 / ramp_s`` and :func:`ramp_targets`, a loaded leg is unloaded exactly by
    lift-off and a new stance leg is loaded over ``ramp_s`` after touch-down: the weights, and
    with them the servo commands, are continuous in time, including at gait starts and stops.
    """

    def __init__(self) -> None:
        self.value = np.ones(N_LEGS)

    def reset(self) -> None:
        """All legs loaded (standing)."""
        self.value = np.ones(N_LEGS)

    def update(self, target: FloatArray, ramp_s: float, dt_s: float) -> FloatArray:
        """Move toward ``target`` (4,) by at most ``dt_s / ramp_s``; return the weights."""
        step = dt_s / ramp_s if ramp_s > 0.0 else 1.0
        self.value = self.value + np.minimum(np.maximum(target - self.value, -step), step)
        return self.value


def vertical_loads(
    feet_xy: FloatArray, weights: FloatArray, com_x_m: float, total_n: float
) -> FloatArray:
    """(4,) vertical ground reactions [N] carrying ``total_n`` with the pitch moment balanced.

    The weighted minimum-norm split ``f = W A^T (A W A^T)^-1 b`` of ``sum f = total_n`` and
    ``sum f x = total_n com_x`` over the feet with weight > 0 (feet xy in B [m]). Roll cannot be
    balanced on a diagonal pair, so only the sagittal moment is; negative shares are clipped.
    """
    x = feet_xy[:, 0]
    wx = weights * x
    # A W A^T + 1e-9 I with A = [1; x] (2 x N_LEGS), solved in closed form (2 x 2, every tick)
    s0, s1, s2 = float(weights.sum()) + 1e-9, float(wx.sum()), float(wx @ x) + 1e-9
    b0, b1 = total_n, total_n * com_x_m
    det = s0 * s2 - s1 * s1
    lam0, lam1 = (s2 * b0 - s1 * b1) / det, (s0 * b1 - s1 * b0) / det
    f = np.maximum(weights * lam0 + wx * lam1, 0.0)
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
        self._lower = ik.lower.reshape(-1)
        self._upper = ik.upper.reshape(-1)

    def reset(self) -> None:
        """Forget the previous target (no velocity term on the next call)."""
        self._q_prev = None

    def command(
        self,
        q_des: FloatArray,
        feet_xy: FloatArray,
        weights: FloatArray,
        dt_s: float,
        jacobians: FloatArray | None = None,
    ) -> FloatArray:
        """(12,) servo targets for kinematic targets ``q_des`` (12,), with the velocity term.

        ``feet_xy`` (4, 2) are the feet in B [m], ``weights`` (4,) the load weights
        (:class:`LoadRamp`); ``dt_s`` the time since the previous call (its ``q_des`` gives the
        velocity; none on the first call after :meth:`reset`). ``jacobians`` (4, 3, 3) at
        ``q_des``, if the caller has them (the IK does), saves a Pinocchio pass.
        """
        qdot = np.zeros_like(q_des)
        if self._q_prev is not None and dt_s > 0.0:
            qdot = (q_des - self._q_prev) / dt_s
        self._q_prev = q_des.copy()
        return self._targets(q_des, feet_xy, weights, qdot, jacobians)

    def static_command(
        self, q_des: FloatArray, feet_xy: FloatArray, weights: FloatArray
    ) -> FloatArray:
        """(12,) servo targets holding ``q_des`` still under the load (no velocity term)."""
        return self._targets(q_des, feet_xy, weights, np.zeros_like(q_des), None)

    def _targets(
        self,
        q_des: FloatArray,
        feet_xy: FloatArray,
        weights: FloatArray,
        qdot: FloatArray,
        jacobians: FloatArray | None,
    ) -> FloatArray:
        """``q_des + (tau_ff + kd qdot) / kp``, capped and within the limits.

        The weight is split by :func:`vertical_loads` with ``weights`` and scaled by
        ``min(1, sum(weights) / 2)`` (two loaded legs carry the robot): the forces are
        continuous in the weights, also where every weight passes through 0 (the touch-down
        instant of a trot without double support) and constant through a cross-fade.
        """
        jac = self._ik.jacobians(q_des) if jacobians is None else jacobians
        scale = min(1.0, float(weights.sum()) / 2.0)
        force_z = scale * vertical_loads(feet_xy, weights, self._com_x_m, self._weight_n)
        tau = self._ik.leg_gravity(q_des) - (jac[:, 2, :] * force_z[:, None]).reshape(-1)
        offset = (tau + self._kd * qdot) / self._kp
        offset = np.minimum(np.maximum(offset, -self._max_offset), self._max_offset)
        q = np.minimum(np.maximum(q_des + offset, self._lower), self._upper)
        return np.asarray(q, dtype=np.float64)
