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

from collections.abc import Sequence

import numpy as np

from services.gait.ik import LegIK, LegJacobians
from shared.config.robot import ServoParams
from shared.layout import N_LEGS


def ramp_targets(phases: Sequence[float], duty: float, ramp: float) -> list[float]:
    """Where each leg's load weight is heading: 1 in stance until ``ramp`` (a fraction of the
    cycle) before lift-off, 0 from then on and through the swing."""
    end = duty - ramp
    return [1.0 if phase < end else 0.0 for phase in phases]


class LoadRamp:
    """Per-leg feedforward load weights in [0, 1], moved toward targets at a bounded rate.

    With the rate ``1 / ramp_s`` and :func:`ramp_targets`, a loaded leg is unloaded exactly by
    lift-off and a new stance leg is loaded over ``ramp_s`` after touch-down: the weights, and
    with them the servo commands, are continuous in time, including at gait starts and stops.
    """

    def __init__(self) -> None:
        self.value = [1.0] * N_LEGS

    def reset(self) -> None:
        """All legs loaded (standing)."""
        self.value = [1.0] * N_LEGS

    def update(self, target: Sequence[float], ramp_s: float, dt_s: float) -> list[float]:
        """Move toward ``target`` (4) by at most ``dt_s / ramp_s``; return the weights."""
        step = dt_s / ramp_s if ramp_s > 0.0 else 1.0
        lo = -step
        # v + min(max(t - v, lo), step), with the in-range case (which it returns as is) first
        value = []
        for v, t in zip(self.value, target, strict=True):
            d = t - v
            value.append(v + (d if lo <= d <= step else min(max(d, lo), step)))
        self.value = value
        return value


def vertical_loads(
    feet_xy: Sequence[Sequence[float]], weights: Sequence[float], com_x_m: float, total_n: float
) -> list[float]:
    """Vertical ground reactions per leg [N] carrying ``total_n`` with the pitch moment balanced.

    The weighted minimum-norm split ``f = W A^T (A W A^T)^-1 b`` of ``sum f = total_n`` and
    ``sum f x = total_n com_x`` over the feet with weight > 0 (feet xy in B [m]; extra entries
    per foot are ignored). Roll cannot be balanced on a diagonal pair, so only the sagittal
    moment is; negative shares are clipped.
    """
    x = [p[0] for p in feet_xy]
    wx = [w * xi for w, xi in zip(weights, x, strict=True)]
    # A W A^T + 1e-9 I with A = [1; x] (2 x N_LEGS), solved in closed form (2 x 2, every tick)
    s0 = sum(weights) + 1e-9
    s1 = sum(wx)
    s2 = sum(a * b for a, b in zip(wx, x, strict=True)) + 1e-9
    b0, b1 = total_n, total_n * com_x_m
    det = s0 * s2 - s1 * s1
    lam0, lam1 = (s2 * b0 - s1 * b1) / det, (s0 * b1 - s1 * b0) / det
    f = [max(w * lam0 + a * lam1, 0.0) for w, a in zip(weights, wx, strict=True)]
    total = sum(f)
    if total <= 0.0:
        return f
    scale = total_n / total
    return [v * scale for v in f]


class ServoFeedforward:
    """Computes ``q_cmd`` from ``q_des`` for the servo gains of :class:`ServoParams`.

    Joint vectors are 12 floats in ``shared.layout`` order.
    """

    def __init__(
        self,
        ik: LegIK,
        servo: ServoParams,
        weight_n: float,
        com_x_m: float,
        max_offset_rad: float,
    ) -> None:
        self._ik = ik
        self._kp: list[float] = np.asarray(servo.kp_nm_per_rad(), dtype=np.float64).tolist()
        self._kd: list[float] = np.asarray(servo.kd_nm_s_per_rad(), dtype=np.float64).tolist()
        self._weight_n = weight_n
        self._com_x_m = com_x_m
        self._max_offset = max_offset_rad
        self._q_prev: list[float] | None = None
        self._lower: list[float] = ik.lower.reshape(-1).tolist()
        self._upper: list[float] = ik.upper.reshape(-1).tolist()

    def reset(self) -> None:
        """Forget the previous target (no velocity term on the next call)."""
        self._q_prev = None

    def command(
        self,
        q_des: list[float],
        feet_xy: Sequence[Sequence[float]],
        weights: Sequence[float],
        dt_s: float,
        jacobians: LegJacobians | None = None,
    ) -> list[float]:
        """Servo targets for kinematic targets ``q_des``, with the velocity term.

        ``feet_xy`` (4 x (x, y, ...)) are the feet in B [m], ``weights`` (4) the load weights
        (:class:`LoadRamp`); ``dt_s`` the time since the previous call (its ``q_des`` gives the
        velocity; none on the first call after :meth:`reset`). ``jacobians`` (4 x 3 x 3) at
        ``q_des``, if the caller has them (the IK does), saves a Pinocchio pass.
        """
        prev = self._q_prev
        if prev is not None and dt_s > 0.0:
            qdot = [(q - p) / dt_s for q, p in zip(q_des, prev, strict=True)]
        else:
            qdot = [0.0] * len(q_des)
        self._q_prev = list(q_des)
        return self._targets(q_des, feet_xy, weights, qdot, jacobians)

    def static_command(
        self, q_des: list[float], feet_xy: Sequence[Sequence[float]], weights: Sequence[float]
    ) -> list[float]:
        """Servo targets holding ``q_des`` still under the load (no velocity term)."""
        return self._targets(q_des, feet_xy, weights, [0.0] * len(q_des), None)

    def _targets(
        self,
        q_des: list[float],
        feet_xy: Sequence[Sequence[float]],
        weights: Sequence[float],
        qdot: list[float],
        jacobians: LegJacobians | None,
    ) -> list[float]:
        """``q_des + (tau_ff + kd qdot) / kp``, capped and within the limits.

        The weight is split by :func:`vertical_loads` with ``weights`` and scaled by
        ``min(1, sum(weights) / 2)`` (two loaded legs carry the robot): the forces are
        continuous in the weights, also where every weight passes through 0 (the touch-down
        instant of a trot without double support) and constant through a cross-fade.
        """
        if jacobians is None:
            jacobians = self._ik.jacobians(np.asarray(q_des, dtype=np.float64)).tolist()
        scale = min(1.0, sum(weights) / 2.0)
        loads = vertical_loads(feet_xy, weights, self._com_x_m, self._weight_n)
        gravity = self._ik.leg_gravity_list(q_des)
        cap = self._max_offset
        # per joint, J^T F for the vertical load F of its leg (row z of the leg's Jacobian)
        load_torque = [
            jz * (scale * load) for load, jac in zip(loads, jacobians, strict=True) for jz in jac[2]
        ]
        out: list[float] = []
        for g, lt, kp, kd, qd, q, lo, hi in zip(
            gravity,
            load_torque,
            self._kp,
            self._kd,
            qdot,
            q_des,
            self._lower,
            self._upper,
            strict=True,
        ):
            # min(max(x, lo), hi), with the in-range case (which it returns as is) first
            offset = (g - lt + kd * qd) / kp
            if not -cap <= offset <= cap:
                offset = min(max(offset, -cap), cap)
            target = q + offset
            out.append(target if lo <= target <= hi else min(max(target, lo), hi))
        return out
