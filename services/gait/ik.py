"""Foot-position inverse kinematics: damped least squares on Pinocchio's foot Jacobians.

Targets are foot-sphere centres in the body frame B (x forward, y left, z up, from the base link
origin), one per leg in ``shared.layout.LEGS`` order; joint vectors are flat 12-vectors in
``shared.layout`` order. The base is held at the identity, so each leg is an independent 3-DoF
chain with a 3x3 Jacobian; all four legs share one Pinocchio pass per iteration.

Per leg and iteration, with e = p_target - p(q) and J = dp/dq (m/rad)::

    dq = J^T (J J^T + lambda^2 I)^-1 e,   lambda^2 = damping^2 + |e|^2   (damped least squares)

The error-dependent damping (Sugihara's Levenberg-Marquardt choice) keeps the step small
where the target is far out of reach, which otherwise makes a straight (singular) leg chatter;
near a reachable target |e| -> 0 and the step is Gauss-Newton.

A joint sitting on a limit whose step would push it further out is frozen (its column is
removed) and the step is recomputed, so the iteration is a projected Gauss-Newton: on an
unreachable target it settles at the closest pose it can reach within the limits (a local
minimum of |e|) and reports ``reachable = False``. Steps are capped, the result is clamped to the
limits, and the output is always finite.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from shared.config.gait import IkConfig
from shared.layout import FOOT_LINKS, JOINT_NAMES, JOINTS_PER_LEG, N_JOINTS, N_LEGS
from shared.robot import RobotModel

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
_NJ = len(JOINTS_PER_LEG)
_EYE3 = np.eye(3)


@dataclass(frozen=True, slots=True)
class IkResult:
    """One IK solve.

    Attributes:
        q_rad: (12,) joint angles within the limits, layout order.
        reachable: (4,) True where the foot error is below ``reach_tol_m``.
        error_m: (4,) remaining foot position error |p_target - p(q)|.
        iterations: Pinocchio passes used.
        jacobians: (4, 3, 3) foot Jacobians at ``q_rad`` [m/rad] (from the last pass).
    """

    q_rad: FloatArray
    reachable: BoolArray
    error_m: FloatArray
    iterations: int
    jacobians: FloatArray


class LegIK:
    """Four-leg DLS IK on a :class:`RobotModel`; owns its own Pinocchio ``Data`` (not thread-safe)."""

    def __init__(self, robot: RobotModel, cfg: IkConfig) -> None:
        self._cfg = cfg
        self._model = robot.pinocchio_model
        self._data = self._model.createData()
        joint_ids = [self._model.getJointId(name) for name in JOINT_NAMES]
        self._iq = np.array([self._model.idx_qs[j] for j in joint_ids], dtype=np.intp)
        self._iv = np.array([self._model.idx_vs[j] for j in joint_ids], dtype=np.intp)
        self._feet = [int(self._model.getFrameId(name, pin.BODY)) for name in FOOT_LINKS]
        # each leg's velocity columns are contiguous in the URDF's order: slices are views
        self._leg_cols = [
            slice(int(self._iv[_NJ * leg]), int(self._iv[_NJ * leg]) + _NJ) for leg in range(N_LEGS)
        ]
        assert np.array_equal(np.r_[tuple(self._leg_cols)], self._iv), "leg joints not contiguous"
        self._q_full = np.array(pin.neutral(self._model), dtype=np.float64)
        self.lower = robot.joint_lower_rad.reshape(N_LEGS, _NJ)
        self.upper = robot.joint_upper_rad.reshape(N_LEGS, _NJ)

    def forward(self, q_rad: FloatArray) -> FloatArray:
        """(4, 3) foot positions in B for joint angles ``q_rad`` (12,)."""
        self._q_full[self._iq] = q_rad
        pin.forwardKinematics(self._model, self._data, self._q_full)
        return np.array(
            [pin.updateFramePlacement(self._model, self._data, f).translation for f in self._feet]
        )

    def jacobians(self, q_rad: FloatArray) -> FloatArray:
        """(4, 3, 3) foot Jacobians in B [m/rad] at ``q_rad`` (12,)."""
        return self._pass(np.asarray(q_rad, dtype=np.float64))[1]

    def leg_gravity(self, q_rad: FloatArray) -> FloatArray:
        """(12,) joint torques holding the legs up against gravity along -z of B [N·m]."""
        self._q_full[self._iq] = q_rad
        g = pin.computeGeneralizedGravity(self._model, self._data, self._q_full)
        return np.asarray(np.asarray(g)[self._iv], dtype=np.float64)

    def _pass(self, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Foot positions (4, 3) and leg Jacobians (4, 3, 3) at ``q`` (4, 3), one Pinocchio pass."""
        model, data = self._model, self._data
        self._q_full[self._iq] = q.reshape(-1)
        pin.computeJointJacobians(model, data, self._q_full)
        pos = np.empty((N_LEGS, 3))
        jac = np.empty((N_LEGS, 3, _NJ))
        for leg, (fid, cols) in enumerate(zip(self._feet, self._leg_cols, strict=True)):
            pos[leg] = pin.updateFramePlacement(model, data, fid).translation
            jac[leg] = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:3, cols]
        return pos, jac

    def _step(self, jac: FloatArray, err: FloatArray, err_sq: FloatArray) -> FloatArray:
        """(4, 3) DLS joint steps for leg Jacobians ``jac``, foot errors ``err`` and |err|^2."""
        jac_t = jac.transpose(0, 2, 1)
        jjt = jac @ jac_t
        jjt += (self._cfg.damping_m**2 + err_sq)[:, None, None] * _EYE3  # lambda^2 grows with |e|
        return np.asarray((jac_t @ np.linalg.solve(jjt, err[:, :, None]))[:, :, 0])

    def solve(self, targets_m: FloatArray, q0_rad: FloatArray) -> IkResult:
        """Joint angles placing each foot at ``targets_m`` (4, 3, B), warm-started at ``q0_rad``.

        Non-finite targets are treated as unreachable and answered with the (clamped) warm start.
        The common path (finite targets, no joint on a limit, small steps) skips the masking,
        the limit projection and the step cap: this runs every control tick.
        """
        cfg = self._cfg
        lower, upper = self.lower, self.upper
        q = np.asarray(q0_rad, dtype=np.float64).reshape(N_LEGS, _NJ)
        q = np.minimum(np.maximum(q, lower), upper)
        finite = np.asarray(np.isfinite(targets_m).all(axis=1), dtype=np.bool_)
        all_finite = bool(finite.all())
        target = targets_m if all_finite else np.where(finite[:, None], targets_m, 0.0)
        tol_sq = cfg.tol_m**2
        iterations = 0
        while True:
            pos, jac = self._pass(q)
            iterations += 1
            err = target - pos
            if not all_finite:
                err[~finite] = 0.0
            err_sq = (err * err).sum(axis=1)
            if iterations > cfg.max_iters or err_sq.max() < tol_sq:
                break
            dq = self._step(jac, err, err_sq)
            at_lower, at_upper = q <= lower, q >= upper
            if at_lower.any() or at_upper.any():
                blocked = (at_lower & (dq < 0.0)) | (at_upper & (dq > 0.0))
                if blocked.any():
                    free = ~blocked
                    dq = self._step(jac * free[:, None, :], err, err_sq) * free
            step = np.abs(dq).max(axis=1)
            if step.max() > cfg.max_step_rad:
                dq *= np.minimum(1.0, cfg.max_step_rad / np.maximum(step, 1e-12))[:, None]
            q_new = np.minimum(np.maximum(q + dq, lower), upper)
            if np.abs(q_new - q).max() < 1e-9:
                break
            q = q_new
        norm = np.sqrt(err_sq)
        reachable = finite & (norm < cfg.reach_tol_m)
        if not all_finite:
            norm[~finite] = np.inf
        return IkResult(q.reshape(N_JOINTS), reachable, norm, iterations, jac)
