"""The thrust MPC core: attitude, rates, thrust model and residual in, thrust commands out.

Pure (no bus, no clock in the control math): ``ThrustMpc.solve`` takes the current attitude θ₀
(roll, pitch, yaw; Z-Y-X), BODY rates ω₀, the applied thrust, M = I⁻¹ B_τ for the current joint
angles (``RobotThrustModel``) and the residual ω̇_res [rad/s², body], solves the condensed QP of
``services.mpc.model`` and returns the first command f ∈ [0, f_max]⁴ [N] with v = sqrt(f / c_f)
[rad/s]. References: roll = pitch = 0, yaw held at its current value, ω = 0.

The Hessian is rebuilt when M or T₀ changed by more than ``solver.hessian_refresh_rel`` (0: on
any change); between rebuilds the last M, T₀ are used for q too, so the QP stays consistent.
A failed or non-finite solve returns zero thrust with ``ok=False`` and resets the warm start.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from services.mpc.model import CondensedModel, PredictionInputs, euler_rate_matrix
from services.mpc.solver import make_backend
from shared.config.mpc import MpcConfig
from shared.config.robot import ThrusterParams
from shared.layout import N_PROPS
from shared.robot import RobotModel
from shared.thrust_model import ang_acc_per_thrust, drag_coefficients_m

FloatArray = npt.NDArray[np.float64]


class RobotThrustModel:
    """M = I⁻¹ B_τ (3, 4) [rad/s² per N] from joint angles, via Pinocchio and shared.thrust_model."""

    def __init__(self, robot: RobotModel, thruster: ThrusterParams, rotor_drag: bool) -> None:
        """Drag torque included when ``rotor_drag``."""
        self.robot = robot
        self.drag_m = drag_coefficients_m(thruster) if rotor_drag else None

    def acc_per_thrust(self, q12: FloatArray) -> FloatArray:
        """M for joint angles ``q12`` (layout order) [rad]."""
        return ang_acc_per_thrust(self.robot.kinematics(q12), self.drag_m)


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
    pred_theta_rad: FloatArray  # (H, 3) predicted roll, pitch, yaw at k = 1..H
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
        self.model = CondensedModel(cfg.horizon_steps, cfg.dt_s, cfg.weights, lag, cfg.input_blocks)
        self._m = np.array(initial_acc_per_thrust, dtype=np.float64)
        self._t = np.eye(3)
        self.backend = make_backend(
            self.model, self.f_max_n, cfg.solver, self.model.blocks(self._m, self._t)
        )
        self.last_command = np.zeros(N_PROPS)

    def reset(self) -> None:
        """Forget the last command and the warm start (plant reset, mode change, e-stop)."""
        self.last_command = np.zeros(N_PROPS)
        self.backend.reset_warm_start()

    def _refresh(self, m: FloatArray, t: FloatArray) -> bool:
        """Adopt (M, T₀) and queue a new P if they moved beyond the tolerance."""
        tol = self.cfg.solver.hessian_refresh_rel
        dm = float(np.abs(m - self._m).max())
        dtm = float(np.abs(t - self._t).max())
        if dm == 0.0 and dtm == 0.0:
            return False
        if tol > 0.0 and dm <= tol * float(np.abs(m).max()) and dtm <= tol:
            return False
        self._m, self._t = m.copy(), t.copy()
        self.backend.set_hessian(*self.model.blocks(self._m, self._t))
        return True

    def solve(
        self,
        rpy_rad: FloatArray,
        omega_rad_s: FloatArray,
        thrust_applied_n: FloatArray,
        acc_per_thrust: FloatArray,
        residual_rad_s2: FloatArray,
    ) -> MpcOutput:
        """One MPC step; never raises on bad numbers (returns zero thrust, ``ok=False``)."""
        t0 = time.perf_counter()
        h = self.cfg.horizon_steps
        arrays = (rpy_rad, omega_rad_s, thrust_applied_n, acc_per_thrust, residual_rad_s2)
        if not all(np.isfinite(a).all() for a in arrays):
            return self._failed("nan_input", 0, 0.0, t0, h)
        rpy = np.asarray(rpy_rad, dtype=np.float64)
        t = euler_rate_matrix(rpy) if self.cfg.model.euler_rate_map else np.eye(3)
        rebuilt = self._refresh(np.asarray(acc_per_thrust, dtype=np.float64), t)
        x = PredictionInputs(
            acc_per_thrust=self._m,
            euler_rate=self._t,
            theta0_rad=rpy,
            omega0_rad_s=np.asarray(omega_rad_s, dtype=np.float64),
            thrust0_n=np.clip(np.asarray(thrust_applied_n, dtype=np.float64), 0.0, None),
            residual_rad_s2=np.asarray(residual_rad_s2, dtype=np.float64),
            thrust_prev_n=self.last_command,
            theta_ref_rad=np.array([0.0, 0.0, rpy[2]]),
        )
        res = self.backend.solve(self.model.gradient(x))
        if not res.ok:
            return self._failed(res.status, res.iterations, res.solve_s, t0, h)
        command = res.u[:N_PROPS].copy()
        self.last_command = command
        theta, _ = self.model.predict(x, res.u)
        return MpcOutput(
            thrust_n=command,
            speed_rad_s=np.sqrt(command / self.c_f),
            ok=True,
            status=res.status,
            iterations=res.iterations,
            solve_us=res.solve_s * 1e6,
            step_us=(time.perf_counter() - t0) * 1e6,
            pred_theta_rad=theta,
            hessian_rebuilt=rebuilt,
        )

    def _failed(self, status: str, iters: int, solve_s: float, t0: float, h: int) -> MpcOutput:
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
            pred_theta_rad=np.zeros((h, 3)),
            hessian_rebuilt=False,
        )
