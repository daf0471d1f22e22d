"""The thrust MPC core: attitude, rates, thrust model and residual in, thrust commands out.

Pure (no bus, no clock in the control math): ``ThrustMpc.solve`` takes the current attitude θ₀
(roll, pitch, yaw; Z-Y-X), BODY rates ω₀, the applied thrust, M = I⁻¹ B_τ for the current joint
angles (``RobotThrustModel``) and the residual ω̇_res [rad/s², body], solves the condensed QP of
``services.mpc.model`` and returns the first command f ∈ [0, f_max]⁴ [N] with v = sqrt(f / c_f)
[rad/s]. References: roll = pitch = 0, yaw held at its current value, ω = 0.

The Hessian is rebuilt when M or T₀ changed by more than ``solver.hessian_refresh_rel`` (0: on
any change; M relative to its largest entry, T₀ through roll and pitch in rad); between
rebuilds the last M, T₀ are used for q too, so the QP solved is always self-consistent.
A failed or non-finite solve returns zero thrust with ``ok=False`` and resets the warm start.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt

from services.mpc.model import CondensedModel, PredictionInputs, euler_rate_matrix
from services.mpc.solver import make_backend
from shared.config.mpc import MpcConfig
from shared.config.robot import ThrusterParams
from shared.layout import N_PROPS
from shared.robot import Kinematics, RobotModel
from shared.thrust_model import drag_coefficients_m

FloatArray = npt.NDArray[np.float64]
_EYE3 = np.eye(3)


class RobotThrustModel:
    """M = I⁻¹ B_τ (3, 4) [rad/s² per N] from joint angles, via Pinocchio and shared.thrust_model.

    ``moment_reference`` "com" is the paper's free body; "support" pins the body at the mean
    ground contact point of the feet in contact (foot centre minus the foot radius along base
    -z), with the inertia about that point; with no foot in contact it is the CoM again.
    """

    def __init__(
        self,
        robot: RobotModel,
        thruster: ThrusterParams,
        rotor_drag: bool,
        moment_reference: Literal["com", "support"] = "com",
        foot_radius_m: float = 0.0,
        *,
        swing_roll_scale: float = 1.0,
    ) -> None:
        """Drag torque included when ``rotor_drag``; ``swing_roll_scale`` multiplies the roll
        entries of props whose leg is out of contact (``mpc.model.swing_roll_scale``)."""
        self.robot = robot
        self.swing_roll_scale = swing_roll_scale
        self.drag_m = drag_coefficients_m(thruster) if rotor_drag else None
        self.support = moment_reference == "support"
        self.foot_radius_m = foot_radius_m
        self.mass_kg = robot.total_mass_kg
        self._last: tuple[bytes, Kinematics] | None = None  # one tick's FK, for M and L

    def _kinematics(self, q12: FloatArray) -> Kinematics:
        """FK of ``q12``, computed once per joint vector (M and L of one tick share it)."""
        key = np.asarray(q12, dtype=np.float64).tobytes()
        if self._last is None or self._last[0] != key:
            self._last = (key, self.robot.kinematics(q12))
        return self._last[1]

    def acc_per_thrust(
        self, q12: FloatArray, contact: tuple[bool, ...] | None = None
    ) -> FloatArray:
        """M for joint angles ``q12`` (layout order) [rad]; ``contact`` per leg (None: all down)."""
        m = self._about_reference(self._kinematics(q12), contact)
        if contact is not None and self.swing_roll_scale != 1.0:
            m[0, ~np.asarray(contact, dtype=bool)] *= self.swing_roll_scale  # prop i on leg i
        return m

    def _about_reference(self, kin: Kinematics, contact: tuple[bool, ...] | None) -> FloatArray:
        """``shared.thrust_model.ang_acc_per_thrust_about`` for this model's reference, with the
        same floating-point operations in the same order (so the same bits; test_controller
        compares them) in a few whole-array steps: its generic np.cross, boolean-mask mean and
        np.eye cost most of the MPC's model time at this size."""
        pivot = None
        if self.support:
            feet = kin.feet_m if contact is None else kin.feet_m[np.asarray(contact, dtype=bool)]
            if len(feet):
                total = feet[0].copy()  # add.reduce over rows: row by row, then / count
                for row in feet[1:]:
                    total += row
                pivot = total / len(feet)
                pivot[2] -= self.foot_radius_m
        if pivot is None:
            r, inertia = kin.props_m - kin.com_m, kin.inertia_kg_m2
        else:
            r = kin.props_m - pivot
            d = kin.com_m - pivot
            inertia = kin.inertia_kg_m2 + self.mass_kg * (float(d @ d) * _EYE3 - np.outer(d, d))
        a, e = r.T, kin.prop_axes.T  # rows x, y, z of r_i and ê_i over the props
        b = np.empty((3, N_PROPS))
        b[0] = a[1] * e[2] - a[2] * e[1]  # r × ê, as np.cross forms it
        b[1] = a[2] * e[0] - a[0] * e[2]
        b[2] = a[0] * e[1] - a[1] * e[0]
        if self.drag_m is not None:
            b = b + e * self.drag_m
        return np.asarray(np.linalg.solve(inertia, b))

    def lateral_acc_per_thrust(self, q12: FloatArray) -> FloatArray:
        """(4,) L [m/s² per N]: the base's body-y acceleration per newton of each thrust, as a
        free body (ê_{i,y} / m; the MPC's lateral velocity state, ``weights.lateral_velocity``)."""
        return np.asarray(self._kinematics(q12).prop_axes[:, 1] / self.mass_kg)


@dataclass(frozen=True, slots=True)
class MpcOutput:
    """One MPC step: the command to publish and what the solver said."""

    thrust_n: FloatArray  # (4,) command, in [0, f_max]
    speed_rad_s: FloatArray  # (4,) sqrt(thrust / c_f)
    ok: bool
    status: str
    iterations: int
    solve_us: float  # the QP backend call (update + solve)
    step_us: float  # the whole step: building q (and P) + solve
    hessian_rebuilt: bool


class ThrustMpc:
    """Receding-horizon thrust allocation for roll (and, weakly, pitch and yaw)."""

    def __init__(
        self,
        cfg: MpcConfig,
        f_max_n: float,
        c_f: float,
        lag_time_constant_s: float | None,
        initial_acc_per_thrust: FloatArray,
    ) -> None:
        """Set up the horizon and the solver once, with P from ``initial_acc_per_thrust``."""
        self.cfg = cfg
        self.f_max_n = min(cfg.thrust_limit_n or f_max_n, f_max_n)
        self.c_f = c_f
        lag = lag_time_constant_s if cfg.model.motor_lag else None
        self.model = CondensedModel(
            cfg.horizon_steps,
            cfg.dt_s,
            cfg.weights,
            lag,
            cfg.input_blocks,
            residual_time_constant_s=cfg.crd.residual_tau_s,
        )
        self._terms = self.model.terms(
            np.array(initial_acc_per_thrust, dtype=np.float64), np.eye(3), np.zeros(N_PROPS)
        )
        self._rp = (0.0, 0.0)  # roll, pitch at which T₀ was last adopted
        self.backend = make_backend(
            self.model,
            self.f_max_n,
            cfg.solver,
            (self._terms.w_theta, self._terms.w_omega),
        )
        self.last_command = np.zeros(N_PROPS)
        self.last_inputs: PredictionInputs | None = None  # of the last successful solve
        self.last_solution = np.zeros(self.model.n_vars)
        self._last_prediction = (np.zeros((4, 3)), np.zeros((3, N_PROPS)))  # Z_θ, T₀M of it

    def reset(self) -> None:
        """Forget the last command and the warm start (plant reset, mode change, e-stop)."""
        self.last_command = np.zeros(N_PROPS)
        self.last_inputs = None
        self.backend.reset_warm_start()

    def _refresh(self, m: FloatArray, rpy: FloatArray, lateral: FloatArray | None) -> bool:
        """Adopt (M, T₀(rpy), L) and queue a new P if they moved beyond the tolerance."""
        tol = self.cfg.solver.hessian_refresh_rel
        roll, pitch = float(rpy[0]), float(rpy[1])
        euler = self.cfg.model.euler_rate_map
        d_angle = max(abs(roll - self._rp[0]), abs(pitch - self._rp[1])) if euler else 0.0
        d_m = float(np.abs(m - self._terms.m).max())
        adopted = self._terms.lateral  # None unless the model has the lateral velocity
        if lateral is not None and adopted is not None:
            d_m = max(d_m, float(np.abs(lateral - adopted).max()))
        if d_m == 0.0 and d_angle == 0.0:
            return False
        if tol > 0.0 and d_m <= tol * float(np.abs(m).max()) and d_angle <= tol:
            return False
        t = euler_rate_matrix(rpy) if euler else np.eye(3)
        self._terms = self.model.terms(m.copy(), t, None if lateral is None else lateral.copy())
        self._rp = (roll, pitch)
        self.backend.set_hessian(self._terms.w_theta, self._terms.w_omega)
        return True

    def solve(
        self,
        rpy_rad: FloatArray,
        omega_rad_s: FloatArray,
        thrust_applied_n: FloatArray,
        acc_per_thrust: FloatArray,
        residual_rad_s2: FloatArray,
        *,
        lateral_acc_per_thrust: FloatArray | None = None,
        lateral_vel_m_s: float = 0.0,
    ) -> MpcOutput:
        """One MPC step; never raises on bad numbers (returns zero thrust, ``ok=False``).

        ``lateral_acc_per_thrust`` L (4,) [m/s² per N] and ``lateral_vel_m_s`` (the base's
        body-y velocity) are read only with a lateral velocity weight, which requires L.
        """
        t0 = time.perf_counter()
        rpy = np.asarray(rpy_rad, dtype=np.float64)
        m = np.asarray(acc_per_thrust, dtype=np.float64)
        lat = None if lateral_acc_per_thrust is None else np.asarray(lateral_acc_per_thrust, float)
        checked = float(m.sum()) + float(rpy.sum())
        if self.model.lateral:
            if lat is None:
                raise ValueError("mpc.weights.lateral_velocity > 0 needs lateral_acc_per_thrust")
            checked += float(lat.sum()) + lateral_vel_m_s
        if not math.isfinite(checked):  # never let NaN reach P
            return self._failed("nan_input", 0, 0.0, t0)
        rebuilt = self._refresh(m, rpy, lat)
        k = self._terms
        x = PredictionInputs(
            acc_per_thrust=k.m,
            euler_rate=k.t,
            theta0_rad=rpy,
            omega0_rad_s=np.asarray(omega_rad_s, dtype=np.float64),
            thrust0_n=np.asarray(thrust_applied_n, dtype=np.float64),
            residual_rad_s2=np.asarray(residual_rad_s2, dtype=np.float64),
            thrust_prev_n=self.last_command,
            theta_ref_rad=np.array([0.0, 0.0, rpy[2]]),
            # the L the Hessian was built with, as acc_per_thrust is the adopted M
            lateral_acc_per_thrust=k.lateral,
            lateral_vel0_m_s=float(lateral_vel_m_s),
        )
        with np.errstate(invalid="ignore", over="ignore"):  # NaN is handled just below
            q, z_theta = self.model.gradient_and_z(x, k)
        if not math.isfinite(float(q.sum())):  # NaN/Inf in ω₀, f₀ or the residual ends up in q
            return self._failed("nan_input", 0, 0.0, t0)
        res = self.backend.solve(q)
        if not res.ok:
            return self._failed(res.status, res.iterations, res.solve_s, t0)
        command = res.u[:N_PROPS].copy()
        self.last_command = command
        self.last_inputs, self.last_solution = x, res.u
        self._last_prediction = (z_theta, k.tm)
        return MpcOutput(
            thrust_n=command,
            speed_rad_s=np.sqrt(command / self.c_f),
            ok=True,
            status=res.status,
            iterations=res.iterations,
            solve_us=res.solve_s * 1e6,
            step_us=(time.perf_counter() - t0) * 1e6,
            hessian_rebuilt=rebuilt,
        )

    def predicted_attitude(self) -> FloatArray:
        """(H, 3) roll, pitch, yaw at k = 1..H of the last successful solve (zeros if none)."""
        x = self.last_inputs
        if x is None:
            return np.zeros((self.model.steps, 3))
        z_theta, tm = self._last_prediction  # of that solve: no kinematic terms redone
        return self.model.predict_attitude(z_theta, x.theta_ref_rad, tm, self.last_solution)

    def _failed(self, status: str, iters: int, solve_s: float, t0: float) -> MpcOutput:
        self.reset()
        zero = np.zeros(N_PROPS)
        return MpcOutput(
            thrust_n=zero,
            speed_rad_s=zero.copy(),
            ok=False,
            status=status,
            iterations=iters,
            solve_us=solve_s * 1e6,
            step_us=(time.perf_counter() - t0) * 1e6,
            hessian_rebuilt=False,
        )
