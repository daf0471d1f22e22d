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

Each solve starts where the last one ended (the gait warm-starts at the previous tick's answer),
so the foot positions and Jacobians of the last Pinocchio pass are kept and reused when the
next pass is at bitwise the same joint angles: a tick then costs one pass fewer.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from shared.config.gait import IkConfig
from shared.layout import FOOT_LINKS, JOINT_NAMES, JOINTS_PER_LEG, N_LEGS
from shared.robot import RobotModel

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
_NJ = len(JOINTS_PER_LEG)
_LWA = pin.LOCAL_WORLD_ALIGNED
_ALL_FREE = (True,) * _NJ
_PACK_Q = struct.Struct(f"{N_LEGS * _NJ}d").pack  # joint angles -> their exact bytes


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


LegJacobians = list[list[list[float]]]  # per leg, the 3x3 foot Jacobian's rows [m/rad]


class IkSolution(NamedTuple):
    """:class:`IkResult` as Python lists (the gait tick's form): q (12), per-leg flags, errors
    and Jacobians (shared with the solver's cache: read-only)."""

    q_rad: list[float]
    reachable: list[bool]
    error_m: list[float]
    iterations: int
    jacobians: LegJacobians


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
        # where the 12 joints sit in Pinocchio's q and v: slices when contiguous (cheaper)
        self._q_at = _as_slice(self._iq)
        self._v_at = _as_slice(self._iv)
        self._frame_cols = list(zip(self._feet, self._leg_cols, strict=True))
        self._memo_key = b""  # the exact joint angles of the last pass, and its results
        self._memo: tuple[list[list[float]], LegJacobians] = ([], [])
        self.lower = robot.joint_lower_rad.reshape(N_LEGS, _NJ)
        self.upper = robot.joint_upper_rad.reshape(N_LEGS, _NJ)
        self._lower_list: list[float] = robot.joint_lower_rad.tolist()
        self._upper_list: list[float] = robot.joint_upper_rad.tolist()
        self._leg_limits = [  # per leg: (lower, upper), 3 joints each
            (tuple(lo), tuple(hi))
            for lo, hi in zip(self.lower.tolist(), self.upper.tolist(), strict=True)
        ]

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

    def leg_gravity(self, q_rad: FloatArray | list[float]) -> FloatArray:
        """(12,) joint torques holding the legs up against gravity along -z of B [N·m]."""
        return np.array(self.leg_gravity_list(q_rad))

    def leg_gravity_list(self, q_rad: FloatArray | list[float]) -> list[float]:
        """:meth:`leg_gravity` as a list of 12 floats."""
        self._q_full[self._q_at] = q_rad
        g = pin.computeGeneralizedGravity(self._model, self._data, self._q_full)
        gravity: list[float] = g[self._v_at].tolist()
        return gravity

    def _pass(self, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Foot positions (4, 3) and leg Jacobians (4, 3, 3) at ``q`` (4, 3), one Pinocchio pass."""
        pos, jac = self._pass_lists(q.reshape(-1).tolist())
        return np.array(pos), np.array(jac)

    def _pass_lists(self, q: list[float]) -> tuple[list[list[float]], LegJacobians]:
        """:meth:`_pass` as nested Python lists, for the scalar solver below.

        At the joint angles of the previous pass (bitwise) it returns that pass's lists again:
        they are shared, not to be modified.
        """
        key = _PACK_Q(*q)
        if key == self._memo_key:
            return self._memo
        model, data = self._model, self._data
        self._q_full[self._q_at] = q
        pin.computeJointJacobians(model, data, self._q_full)
        pos = []
        jac = []
        for fid, cols in self._frame_cols:
            pos.append(pin.updateFramePlacement(model, data, fid).translation.tolist())
            jac.append(pin.getFrameJacobian(model, data, fid, _LWA)[:3, cols].tolist())
        self._memo_key, self._memo = key, (pos, jac)
        return pos, jac

    def solve(self, targets_m: FloatArray, q0_rad: FloatArray) -> IkResult:
        """Joint angles placing each foot at ``targets_m`` (4, 3, B), warm-started at ``q0_rad``.

        Non-finite targets are treated as unreachable and answered with the (clamped) warm start.
        """
        target = np.asarray(targets_m, dtype=np.float64).tolist()
        sol = self.solve_lists(target, np.ravel(q0_rad).tolist())
        return IkResult(
            np.array(sol.q_rad),
            np.array(sol.reachable, dtype=np.bool_),
            np.array(sol.error_m),
            sol.iterations,
            np.array(sol.jacobians),
        )

    def solve_lists(self, target: list[list[float]], q0: list[float]) -> IkSolution:
        """:meth:`solve` on Python lists: (4 x 3) targets and a 12-float warm start.

        The arithmetic is on Python floats, leg by leg: at 3x3 per leg that is several times
        faster than batched numpy calls, and the gait runs it every control tick.
        """
        cfg = self._cfg
        lower, upper = self._lower_list, self._upper_list
        # min(max(v, lo), hi) throughout, with the in-range case (which it returns as is) first
        q = [
            v if lo <= v <= hi else min(max(v, lo), hi)
            for v, lo, hi in zip(q0, lower, upper, strict=True)
        ]
        isfinite = math.isfinite
        finite = [isfinite(t[0]) and isfinite(t[1]) and isfinite(t[2]) for t in target]
        tol_sq, damping_sq, max_step = cfg.tol_m**2, cfg.damping_m**2, cfg.max_step_rad
        iterations = 0
        while True:
            pos, jac = self._pass_lists(q)
            iterations += 1
            err = [
                [t[0] - p[0], t[1] - p[1], t[2] - p[2]] if ok else [0.0, 0.0, 0.0]
                for t, p, ok in zip(target, pos, finite, strict=True)
            ]
            err_sq = [e[0] * e[0] + e[1] * e[1] + e[2] * e[2] for e in err]
            if iterations > cfg.max_iters or max(err_sq) < tol_sq:
                break
            q_new: list[float] = []
            moved = False  # some joint moved by 1e-9 rad or more
            for leg, ((l0, l1, l2), (u0, u1, u2)) in enumerate(self._leg_limits):
                v0, v1, v2 = q[_NJ * leg : _NJ * leg + _NJ]
                lam_sq = damping_sq + err_sq[leg]
                d0, d1, d2 = _dls_step(jac[leg], err[leg], lam_sq, _ALL_FREE)
                if v0 <= l0 or v0 >= u0 or v1 <= l1 or v1 >= u1 or v2 <= l2 or v2 >= u2:
                    free = (
                        not ((v0 <= l0 and d0 < 0.0) or (v0 >= u0 and d0 > 0.0)),
                        not ((v1 <= l1 and d1 < 0.0) or (v1 >= u1 and d1 > 0.0)),
                        not ((v2 <= l2 and d2 < 0.0) or (v2 >= u2 and d2 > 0.0)),
                    )
                    if not all(free):  # a joint on a limit pushing out: freeze it, step again
                        d0, d1, d2 = _dls_step(jac[leg], err[leg], lam_sq, free)
                step = max(abs(d0), abs(d1), abs(d2))
                if step > max_step:
                    scale = max_step / step
                    d0, d1, d2 = d0 * scale, d1 * scale, d2 * scale
                n0, n1, n2 = v0 + d0, v1 + d1, v2 + d2
                if not l0 <= n0 <= u0:
                    n0 = min(max(n0, l0), u0)
                if not l1 <= n1 <= u1:
                    n1 = min(max(n1, l1), u1)
                if not l2 <= n2 <= u2:
                    n2 = min(max(n2, l2), u2)
                moved = (
                    moved or abs(n0 - v0) >= 1e-9 or abs(n1 - v1) >= 1e-9 or abs(n2 - v2) >= 1e-9
                )
                q_new += (n0, n1, n2)
            if not moved:
                break
            q = q_new
        norm = [math.sqrt(v) if ok else math.inf for v, ok in zip(err_sq, finite, strict=True)]
        reachable = [ok and n < cfg.reach_tol_m for n, ok in zip(norm, finite, strict=True)]
        return IkSolution(q, reachable, norm, iterations, jac)


def _as_slice(index: npt.NDArray[np.intp]) -> slice | npt.NDArray[np.intp]:
    """``index`` as a slice where it is a contiguous ascending run, else as it is."""
    start = int(index[0])
    if np.array_equal(index, np.arange(start, start + len(index))):
        return slice(start, start + len(index))
    return index


def _dls_step(
    jac: list[list[float]], err: list[float], lam_sq: float, free: tuple[bool, ...]
) -> tuple[float, float, float]:
    """One leg's DLS step ``J^T (J J^T + lam_sq I)^-1 e`` with the non-``free`` columns of J zeroed.

    ``J J^T + lam_sq I`` is symmetric positive definite (lam_sq > 0), solved by its adjugate.
    """
    (a0, a1, a2), (b0, b1, b2), (c0, c1, c2) = jac
    if free is not _ALL_FREE:
        f0, f1, f2 = (1.0 if f else 0.0 for f in free)
        a0, b0, c0 = a0 * f0, b0 * f0, c0 * f0
        a1, b1, c1 = a1 * f1, b1 * f1, c1 * f1
        a2, b2, c2 = a2 * f2, b2 * f2, c2 * f2
    m00 = a0 * a0 + a1 * a1 + a2 * a2 + lam_sq
    m11 = b0 * b0 + b1 * b1 + b2 * b2 + lam_sq
    m22 = c0 * c0 + c1 * c1 + c2 * c2 + lam_sq
    m01 = a0 * b0 + a1 * b1 + a2 * b2
    m02 = a0 * c0 + a1 * c1 + a2 * c2
    m12 = b0 * c0 + b1 * c1 + b2 * c2
    k00 = m11 * m22 - m12 * m12
    k01 = m02 * m12 - m01 * m22
    k02 = m01 * m12 - m02 * m11
    k11 = m00 * m22 - m02 * m02
    k12 = m01 * m02 - m00 * m12
    k22 = m00 * m11 - m01 * m01
    inv_det = 1.0 / (m00 * k00 + m01 * k01 + m02 * k02)
    e0, e1, e2 = err
    y0 = (k00 * e0 + k01 * e1 + k02 * e2) * inv_det
    y1 = (k01 * e0 + k11 * e1 + k12 * e2) * inv_det
    y2 = (k02 * e0 + k12 * e1 + k22 * e2) * inv_det
    return a0 * y0 + b0 * y1 + c0 * y2, a1 * y0 + b1 * y1 + c1 * y2, a2 * y0 + b2 * y1 + c2 * y2
