"""The hardware plant's tick, without the bus: devices in, RobotState out, commands applied.

``HardwarePlant.step(tick)`` reads the servos and the flight controller, assesses faults,
estimates the base state, selects commands (``CommandInbox``, shared with the simulator),
passes them through the :class:`Supervisor` and sends what it allows. The returned RobotState
is the state at ``tick``; ``t_s = tick * control_dt`` (the plant owns time).

Fields that hardware cannot measure are ``None`` (contacts, contact forces, angular
acceleration) and the push is zero. ``thrust_n`` / ``prop_speed_rad_s`` are ESTIMATES: the
FC's echoed outputs (or, without a fresh echo, the command sent) through the ESC table and the
first-order motor lag of the robot parameters.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from services.hardware.estimator import BaseEstimator
from services.hardware.frames import FcFrames
from services.hardware.interfaces import FcSnapshot, FlightController, JointReading, ServoBus
from services.hardware.safety import Decision, Supervisor
from services.hardware.units import EscMap
from shared.bus import DropCounter
from shared.config.robot import RobotParams
from shared.config.stack import StackConfig
from shared.inbox import plant_inbox
from shared.layout import JOINT_NAMES
from shared.messages import RobotState
from shared.robot import RobotModel
from shared.rotations import rpy_to_quat_xyzw

FloatArray = npt.NDArray[np.float64]
_OUTPUT_TOLERANCE_US = 25
_OUTPUT_MISMATCH_S = 0.5


def _t(a: FloatArray) -> tuple[float, ...]:
    return tuple(float(v) for v in np.ravel(a))


class HardwarePlant:
    """One robot's devices, estimator, inbox and supervisor (see the module docstring)."""

    def __init__(
        self,
        cfg: StackConfig,
        *,
        params: RobotParams,
        model: RobotModel,
        servo: ServoBus,
        fc: FlightController,
        drops: DropCounter,
    ) -> None:
        """Devices already connected; the first servo reading becomes the hold pose."""
        hw = cfg.hardware
        self.cfg, self.hw, self.params = cfg, hw, params
        self.servo, self.fc = servo, fc
        self.dt_s = cfg.rates.control_dt_s
        self.frames = FcFrames(hw.fc.imu_mount_rpy_rad)
        self.esc = EscMap(hw.calibration.esc, params.thruster)
        self.estimator = BaseEstimator(model, hw.estimator, params.contact.foot_radius_m)
        first = servo.read()
        self.inbox = plant_inbox(
            model,
            stand_rad=np.asarray(params.stand.joint_angles_rad, dtype=np.float64),
            thruster=params.thruster,
            safety=hw.safety.commands,
            control_hz=cfg.rates.control_hz,
            drops=drops,
            due=None,
            initial_rad=first.position_rad,
        )
        cap = hw.safety.max_thrust_n
        v_cap = self.esc.v_max_rad_s
        if cap is not None:
            v_cap = min(v_cap, float(self.esc.speed_for_thrust(cap)))
        self.supervisor = Supervisor(
            hw.safety,
            joint_lower_rad=model.joint_lower_rad,
            joint_upper_rad=model.joint_upper_rad,
            control_dt_s=self.dt_s,
            initial_goal_rad=first.position_rad,
            v_max_rad_s=v_cap,
        )
        self._lag = 1.0 - math.exp(-self.dt_s / params.thruster.time_constant_s)
        self.prop_speed = np.zeros(4)
        self.sent_pwm = self.esc.pwm_for_speed(np.zeros(4))
        self.sent_goal = first.position_rad
        self.faults: list[str] = []
        self.last_reading: JointReading = first
        self.last_decision: Decision | None = None
        self._mismatch_s = 0.0

    # -- faults ---------------------------------------------------------------------------

    def assess(self, reading: JointReading, snap: FcSnapshot) -> list[str]:
        """Every current fault, in words (empty: healthy)."""
        hw, out = self.hw, []
        stale = [JOINT_NAMES[j] for j in np.flatnonzero(reading.age_s > hw.servo.read_timeout_s)]
        if stale:
            out.append(f"servo link lost: {', '.join(stale)}")
        errs = [JOINT_NAMES[j] for j in np.flatnonzero(reading.hw_error)]
        if errs:
            out.append(f"servo hardware error: {', '.join(errs)}")
        if snap.heartbeat_age_s > hw.fc.heartbeat_timeout_s:
            out.append(f"flight controller link lost (heartbeat {snap.heartbeat_age_s:.1f} s old)")
        elif snap.attitude_age_s > hw.fc.attitude_timeout_s:
            out.append(f"flight controller attitude stale ({snap.attitude_age_s * 1e3:.0f} ms)")
        if self._mismatch_s > _OUTPUT_MISMATCH_S:
            out.append("ESC outputs do not follow the commands (SERVO_OUTPUT_RAW)")
        return out

    def _check_outputs(self, snap: FcSnapshot) -> None:
        fresh = snap.outputs_us is not None and snap.outputs_age_s < 3.0 / self.hw.fc.outputs_hz
        if self.supervisor.armed and not self.hw.dry_run and fresh and snap.outputs_us is not None:
            off = np.abs(snap.outputs_us - self.sent_pwm).max() > _OUTPUT_TOLERANCE_US
            self._mismatch_s = self._mismatch_s + self.dt_s if off else 0.0
        else:
            self._mismatch_s = 0.0

    # -- the tick -------------------------------------------------------------------------

    def step(self, tick: int) -> RobotState:
        """Read, estimate, decide, send; the RobotState at ``tick``."""
        reading = self.servo.read()
        snap = self.fc.snapshot()
        self._check_outputs(snap)
        self.faults = self.assess(reading, snap)
        sup = self.supervisor
        ticks_armed = (tick - sup.arm_tick) * self.dt_s
        if (
            sup.armed
            and not self.hw.dry_run
            and not snap.armed
            and snap.heartbeat_age_s < ticks_armed
        ):
            sup.disarm("the flight controller disarmed itself")
        rpy, omega = self.frames.body_attitude(snap.rpy_rad, snap.rates_rad_s)
        acc = snap.acc_m_s2 if snap.imu_age_s < self.hw.estimator.imu_timeout_s else None
        force = self.frames.body_specific_force(acc) if acc is not None else None
        est = self.estimator.update(
            rpy_rad=rpy,
            omega_b=omega,
            specific_force_b=force,
            q=reading.position_rad,
            qd=reading.velocity_rad_s,
            dt_s=self.dt_s,
        )
        sel = self.inbox.select(tick)
        decision = sup.step(sel, tick, self.faults)
        self.sent_goal = self.servo.write(decision.joint_goal_rad)
        self.sent_pwm = self.fc.send_outputs(self.esc.pwm_for_speed(decision.prop_speed_rad_s))
        echo_ok = snap.outputs_us is not None and snap.outputs_age_s < 3.0 / self.hw.fc.outputs_hz
        applied = snap.outputs_us if echo_ok and snap.outputs_us is not None else self.sent_pwm
        target = self.esc.speed_for_pwm(applied)
        self.prop_speed = self.prop_speed + (target - self.prop_speed) * self._lag
        self.last_reading, self.last_decision = reading, decision
        return RobotState(
            tick=tick,
            t_s=tick * self.dt_s,
            base_pos_m=_t(est.pos_m),  # type: ignore[arg-type]
            base_quat_xyzw=_t(rpy_to_quat_xyzw(rpy)),  # type: ignore[arg-type]
            base_rpy_rad=_t(rpy),  # type: ignore[arg-type]
            base_lin_vel_m_s=_t(est.lin_vel_m_s),  # type: ignore[arg-type]
            base_ang_vel_rad_s=_t(omega),  # type: ignore[arg-type]
            joint_pos_rad=_t(reading.position_rad),
            joint_vel_rad_s=_t(reading.velocity_rad_s),
            joint_torque_nm=_t(reading.torque_nm),
            foot_pos_body_m=_t(est.feet_body_m),
            thrust_n=_t(self.esc.thrust_for_speed(self.prop_speed)),
            prop_speed_rad_s=_t(self.prop_speed),
            push_force_world_n=(0.0, 0.0, 0.0),
            joint_cmd_age_ticks=sel.joint_age_ticks,
            thrust_cmd_age_ticks=sel.thrust_age_ticks,
            estop=sel.estop,
        )
