"""The gait core: schedule -> foot targets -> joint targets, one control tick at a time.

Pure (no I/O, no clock): each :meth:`GaitController.step` takes the plant's sim time and base
attitude/velocity and returns the joint position targets and the schedule. When which gait
runs is :class:`.sequencer.Sequencer`'s business; this module moves the feet.

Foot targets are foot-sphere centres in the body frame B. Per leg:

* stance: the foot moves backward in B, ``dp/dt = -(v + omega x p)``, and slews to the nominal
  height ``-(body_height - foot_radius)``; these feet carry the body, as the position-controlled
  servos do on the hardware. ``v`` is the ramped command plus ``stance_speed_gain (v_d - v_meas)``,
  ``omega`` the commanded yaw rate plus the heading hold's correction.
* swing: from where the foot lifted off to the Raibert point ``p_d`` at the nominal height
  (:mod:`.placement`), along :mod:`.swing`'s curve in the level yaw frame H (touch-down is placed
  relative to gravity, not tilted with the body); ``p_d`` is re-evaluated every tick.
* every foot: plus the posture correction ``dz`` (:mod:`.placement`) from pitch and roll.

The footprint (Raibert's ``p_ref``) is the hips' rectangle shifted in x to centre it on the CoM
(so a trot's diagonals cross under it) at the gait's width ``foot_y_m``.

Feet are integrated from their own previous target, never snapped to a reference, so a gait
or velocity switch cannot make the joint targets jump. Joint targets are the IK solution plus
the servo feedforward (:mod:`.servo_ff`), whose load weights ramp (:class:`.servo_ff.LoadRamp`).

Inside the tick, per-leg state is Python lists (feet: 4 x [x, y, z]) and the arithmetic is on
floats: at four legs a numpy call costs more than the math it does. Outputs are tuples, the form
the messages carry; :class:`GaitOutput` gives numpy copies on request.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from services.gait.command import Command, HeadingHold, Vel3, VelocityFilter, VelocityRamp
from services.gait.ik import LegIK
from services.gait.placement import hip_velocity, posture_targets, raibert_placement
from services.gait.schedule import leg_phases, stance_flags, swing_progress
from services.gait.sequencer import Sequencer
from services.gait.servo_ff import LoadRamp, ServoFeedforward
from services.gait.swing import swing_position
from shared.config.gait import STAND, GaitConfig
from shared.config.robot import RobotParams
from shared.layout import LEG_SIDE, N_LEGS
from shared.robot import RobotModel
from shared.rotations import Rows3, tilt_matrix, to_body, to_level

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
Feet = list[list[float]]  # 4 x [x, y, z] [m]
GRAVITY_M_S2 = 9.81


class Observation(NamedTuple):
    """What the gait reads from a RobotState: sim time and the base's attitude and velocity.

    Per-tick records here are named tuples: as immutable as a frozen dataclass, and several
    times cheaper to build.
    """

    t_s: float
    rpy_rad: Sequence[float] | FloatArray  # (3,) roll, pitch, yaw, Z-Y-X
    lin_vel_world_m_s: Sequence[float] | FloatArray  # (3,) base velocity in W
    ang_vel_body_rad_s: Sequence[float] | FloatArray  # (3,) base angular velocity in B


class GaitOutput(NamedTuple):
    """One tick's answer: joint targets, schedule and foot targets, as the messages carry them.

    Fields are tuples of Python floats and bools (flat 12-vectors in ``shared.layout`` order);
    the properties below are numpy copies of them.
    """

    joint_pos_rad: tuple[float, ...]  # (12) servo targets: the IK solution plus the feedforward
    ik_joint_pos_rad: tuple[float, ...]  # (12) the IK solution for the foot targets
    gait: str
    leg_phase: tuple[float, ...]  # (4) per-leg phase in [0, 1); 0 while standing
    leg_stance: tuple[bool, ...]  # (4)
    foot_target_body_m: tuple[float, ...]  # (12) B, posture correction included, leg-major
    ik_ok: tuple[bool, ...]  # (4) IK reached the target within reach_tol_m
    velocity: Vel3  # the (ramped) velocity in use: vx, vy [m/s], yaw rate [rad/s]

    @property
    def q_rad(self) -> FloatArray:
        """(12,) servo targets [rad]."""
        return np.array(self.joint_pos_rad)

    @property
    def q_ik_rad(self) -> FloatArray:
        """(12,) the IK solution for :attr:`foot_targets_m` [rad]."""
        return np.array(self.ik_joint_pos_rad)

    @property
    def phase(self) -> FloatArray:
        """(4,) per-leg phase in [0, 1)."""
        return np.array(self.leg_phase)

    @property
    def stance(self) -> BoolArray:
        """(4,) stance flags."""
        return np.array(self.leg_stance, dtype=np.bool_)

    @property
    def foot_targets_m(self) -> FloatArray:
        """(4, 3) foot targets in B [m]."""
        return np.array(self.foot_target_body_m).reshape(N_LEGS, 3)

    @property
    def reachable(self) -> BoolArray:
        """(4,) IK reached the target within ``reach_tol_m``."""
        return np.array(self.ik_ok, dtype=np.bool_)

    @property
    def cmd_vel(self) -> FloatArray:
        """(3,) the velocity in use: vx, vy [m/s], yaw rate [rad/s]."""
        return np.array(self.velocity)


class GaitController:
    """Turns a :class:`Command` and :class:`Observation` stream into joint targets."""

    def __init__(self, robot: RobotModel, params: RobotParams, cfg: GaitConfig) -> None:
        self._cfg = cfg
        self._ik = LegIK(robot, cfg.ik)
        self._stand_q = np.array(params.stand.joint_angles_rad, dtype=np.float64)
        self._stand_xy = [(x, y) for x, y, _ in self._ik.forward(self._stand_q).tolist()]
        height = cfg.body_height_m or params.stand.base_height_m
        self._foot_z = -(height - params.contact.foot_radius_m)
        hips_xy = robot.hip_positions_body[:, :2]
        com_x = float(robot.com_body(self._stand_q)[0])
        footprint_x = hips_xy[:, 0] - hips_xy[:, 0].mean() + com_x  # centred on the CoM
        side = np.asarray(LEG_SIDE, dtype=np.float64)
        self._footprints = {  # each gait's Raibert reference points p_ref (4 x (x, y)) in B
            name: [
                (float(x), float(y))
                for x, y in zip(
                    footprint_x + gait.foot_x_offset_m, side * gait.foot_y_m, strict=True
                )
            ]
            for name, gait in cfg.gaits.items()
        }
        weight_n = robot.total_mass_kg * GRAVITY_M_S2
        self._ff = ServoFeedforward(self._ik, params.servo, weight_n, com_x, cfg.max_ff_offset_rad)
        self._ramp = VelocityRamp(cfg.accel_limit_m_s2, cfg.yaw_accel_limit_rad_s2)
        self._vfilt = VelocityFilter(cfg.velocity_filter_tau_s)
        self._load = LoadRamp()
        self._heading = HeadingHold(cfg.heading_gain_1_s, cfg.max_heading_rate_rad_s)
        self._seq = Sequencer(cfg)
        self.restart(0.0)

    # ------------------------------------------------------------------ requests

    def request(self, command: Command) -> None:
        """Ask for ``command``; it takes effect at the next cycle boundary (at once if standing)."""
        if not command.is_stand and command.gait not in self._cfg.gaits:
            raise ValueError(f"unknown gait {command.gait!r}; known: {self._cfg.names()}")
        self._seq.request(command)

    def restart(self, t_s: float, q_rad: FloatArray | None = None) -> None:
        """Start over at ``t_s`` standing on the feet of ``q_rad`` (default: the stand pose).

        The last requested command is kept and resumes after ``start_delay_s`` of standing. From
        a given pose (e.g. held by an e-stop mid-stride) the feedforward load weights continue
        from where they were and ramp up, and raised feet come down at ``height_rate_m_s``.
        """
        q = self._stand_q if q_rad is None else np.asarray(q_rad, dtype=np.float64)
        self._q: list[float] = q.reshape(-1).tolist()
        self._ff.reset()
        self._feet: Feet = self._ik.forward(q).tolist()
        self._liftoff_h: Feet = [f.copy() for f in self._feet]  # lift-off points in the level H
        self._stance = [True] * N_LEGS
        self._t_prev = t_s
        self._seq.restart(t_s)
        if q_rad is None:
            self._load.reset()  # else keep the weights: they ramp up from the held pose's
        self._ramp.reset()
        self._vfilt.reset()
        self._heading.reset()
        self._last = self._standing_output()

    @property
    def gait_name(self) -> str:
        """The gait stepping now (``stand`` once every foot holds, or before the first step)."""
        return self._seq.gait_name

    @property
    def last_output(self) -> GaitOutput:
        """The most recent output (after a restart: standing on the restart pose)."""
        return self._last

    def hold_output(self) -> GaitOutput:
        """The last output made static: its pose, with the load but no velocity feedforward.

        What an e-stop holds; :meth:`restart` from its ``q_ik_rad`` continues without a jump.
        """
        last = self._last
        if not self._cfg.servo_feedforward:
            return last
        q_cmd = self._ff.static_command(
            list(last.ik_joint_pos_rad), last.foot_targets_m.tolist(), self._load.value
        )
        return last._replace(joint_pos_rad=tuple(q_cmd))

    # ------------------------------------------------------------------ the tick

    def step(self, obs: Observation) -> GaitOutput:
        """Advance to ``obs.t_s`` and return this tick's targets."""
        dt = max(obs.t_s - self._t_prev, 0.0)
        self._t_prev = obs.t_s
        rpy = obs.rpy_rad
        roll, pitch, yaw = float(rpy[0]), float(rpy[1]), float(rpy[2])
        lin = obs.lin_vel_world_m_s
        v_meas = self._vfilt.update(float(lin[0]), float(lin[1]), yaw, dt)
        seq = self._seq
        seq.advance(obs.t_s)
        weights = self._load.update(seq.load_target(obs.t_s), self._cfg.load_ramp_s, dt)
        v_des = self._ramp.update(seq.velocity_target(), dt)
        seq.note_velocity(self._ramp.is_zero)
        clock = seq.clock
        walking = clock is not None
        tilt = tilt_matrix(roll, pitch)
        # what the stance feet execute: v_d plus the speed feedback and the heading correction
        fx, fy = v_des[0], v_des[1]
        if walking:
            gain = self._cfg.stance_speed_gain
            fx += gain * (v_des[0] - v_meas[0])
            fy += gain * (v_des[1] - v_meas[1])
        v_feet = (fx, fy, v_des[2] + self._heading.update(yaw, v_des[2], dt, walking))

        if clock is None:
            phases = [0.0] * N_LEGS
            stance = [True] * N_LEGS
        else:
            phases = leg_phases(clock.phase, clock.timing)
            stance = stance_flags(phases, clock.timing)
        self._move_stance_feet(stance, v_feet, dt)
        if walking:
            lifted = [was and not now for was, now in zip(self._stance, stance, strict=True)]
            self._lift_off(lifted, phases, v_feet, dt, tilt)
            yaw_rate = float(obs.ang_vel_body_rad_s[2])
            self._move_swing_feet(
                stance, phases, v_meas=v_meas, yaw_rate_meas=yaw_rate, v_des=v_feet, tilt=tilt
            )
        self._stance = stance

        k_pitch, k_roll = self._posture_gains()
        targets = posture_targets(
            self._feet, pitch, roll, k_pitch=k_pitch, k_roll=k_roll, max_dz_m=self._cfg.max_dz_m
        )
        ik = self._ik.solve_lists(targets, self._q)
        self._q = ik.q_rad
        q_cmd = ik.q_rad
        if self._cfg.servo_feedforward:
            q_cmd = self._ff.command(ik.q_rad, targets, weights, dt, ik.jacobians)
        self._last = GaitOutput(
            joint_pos_rad=tuple(q_cmd),
            ik_joint_pos_rad=tuple(ik.q_rad),
            gait=self._seq.gait_name,
            leg_phase=tuple(phases),
            leg_stance=tuple(stance),
            foot_target_body_m=tuple(itertools.chain.from_iterable(targets)),
            ik_ok=tuple(ik.reachable),
            velocity=v_des,
        )
        return self._last

    # ------------------------------------------------------------------ pieces

    def _standing_output(self) -> GaitOutput:
        """The output for standing still on the current feet and joint angles."""
        q_cmd = self._q
        if self._cfg.servo_feedforward:
            q_cmd = self._ff.static_command(self._q, self._feet, self._load.value)
        return GaitOutput(
            joint_pos_rad=tuple(q_cmd),
            ik_joint_pos_rad=tuple(self._q),
            gait=STAND,
            leg_phase=(0.0,) * N_LEGS,
            leg_stance=(True,) * N_LEGS,
            foot_target_body_m=tuple(itertools.chain.from_iterable(self._feet)),
            ik_ok=(True,) * N_LEGS,
            velocity=(0.0, 0.0, 0.0),
        )

    def _move_stance_feet(self, stance: list[bool], v_des: Vel3, dt: float) -> None:
        """Stance feet move by -(v_d + omega_d x p) dt in B and slew to the nominal height."""
        vx, vy, w = v_des
        rate = self._cfg.height_rate_m_s * dt
        foot_z = self._foot_z
        for foot, on in zip(self._feet, stance, strict=True):
            if on:
                x, y, z = foot
                hx, hy = hip_velocity(vx, vy, w, x, y)
                foot[0] = x - hx * dt
                foot[1] = y - hy * dt
                foot[2] = z + min(max(foot_z - z, -rate), rate)

    def _lift_off(
        self,
        lifted: list[bool],
        phases: list[float],
        v_feet: Vel3,
        dt: float,
        tilt: Rows3,
    ) -> None:
        """Record the lift-off points (in H) of the legs that entered swing during this tick.

        The foot kept its stance motion from the last tick up to the phase crossing, so the swing
        curve (which starts with that velocity) continues it without a kink.
        """
        clock = self._seq.clock
        if clock is None or not any(lifted):
            return
        timing = clock.timing
        progress = swing_progress(phases, timing)
        vx, vy, w = v_feet
        for leg, up in enumerate(lifted):
            if up:
                x, y, z = self._feet[leg]
                hx, hy = hip_velocity(vx, vy, w, x, y)
                extra = max(dt - progress[leg] * timing.swing_s, 0.0)
                self._liftoff_h[leg] = to_level(tilt, (x + -hx * extra, y + -hy * extra, z))

    def _reference_xy(self) -> list[tuple[float, float]]:
        """Raibert reference points (4 x (x, y)): the gait's footprint, or the stand's when stopping."""
        gait = self._seq.gait
        if self._seq.stopping or gait is None:
            return self._stand_xy
        return self._footprints[self._seq.gait_name]

    def _move_swing_feet(
        self,
        stance: list[bool],
        phases: list[float],
        *,
        v_meas: tuple[float, float],
        yaw_rate_meas: float,
        v_des: Vel3,
        tilt: Rows3,
    ) -> None:
        """Swing feet follow the swing curve from lift-off to the Raibert touch-down point.

        The curve lives in the level yaw frame H (``tilt`` maps B to H), so the touch-down point
        is placed relative to gravity, not tilted with the body; the result is mapped to B.
        """
        clock, gait = self._seq.clock, self._seq.gait
        assert clock is not None and gait is not None
        if all(stance):
            return
        timing = clock.timing
        horizon = timing.stance_s if self._cfg.raibert_horizon == "stance" else timing.period_s
        progress = swing_progress(phases, timing)
        refs = self._reference_xy()
        vx, vy, w = v_des
        mx, my = v_meas
        foot_z = self._foot_z
        for leg, on in enumerate(stance):
            if on:
                continue
            rx, ry = refs[leg]
            ex, ey = raibert_placement(
                (rx, ry),
                hip_velocity(mx, my, yaw_rate_meas, rx, ry),
                hip_velocity(vx, vy, w, rx, ry),
                horizon_s=horizon,
                gain_s=gait.raibert_gain_s,
                max_step_m=self._cfg.max_step_m,
            )
            start = self._liftoff_h[leg]
            sx, sy = hip_velocity(vx, vy, w, start[0], start[1])  # the ground, seen from B
            tx, ty = hip_velocity(vx, vy, w, ex, ey)
            path_h = swing_position(
                start,
                (ex, ey, foot_z),
                progress[leg],
                gait.swing_clearance_m,
                start_vel_m_s=(-sx, -sy),
                end_vel_m_s=(-tx, -ty),
                duration_s=timing.swing_s,
            )
            self._feet[leg] = to_body(tilt, path_h)

    def _posture_gains(self) -> tuple[float, float]:
        """(k_pitch, k_roll) of the gait in use, or the stand gains."""
        gait = self._seq.gait
        if gait is None:
            return self._cfg.stand_k_pitch, self._cfg.stand_k_roll
        return gait.k_pitch, gait.k_roll
