"""Command intake of the plant: validation, tick bookkeeping, and the safety fallbacks.

The bus has already dropped undecodable, wrong-length and non-finite payloads. This layer
refuses what is well-formed but unsafe or out of sequence, and counts each refusal in the bus's
drop counters (so Health shows them) under ``cmd/joints`` / ``cmd/thrust``:

* ``out_of_range``: a joint target outside the URDF limits, a thrust above ``f_max`` or a prop
  speed above ``v_max``;
* ``inconsistent``: ``thrust_n`` and ``prop_speed_rad_s`` disagree (``f != c_f v²``);
* ``future_tick``: a tick the plant has not published yet (e.g. a reply from before a reset);
* ``stale``: older than the command already held (or, in lockstep, than the current tick);
* ``not_due``: lockstep, a scheduled command for a tick the schedule does not wait for (it would
  race the plant and break determinism);
* ``estop``: a joint or thrust command while the e-stop owns the targets, or one answering a
  state that still reported the e-stop (``RobotState.estop``) after the release;
* ``fault``: a joint or thrust command after a fall was declared, until the plant's reset.

A refused command still ANSWERS its tick (the sender did reply, so lockstep goes on), but the
plant keeps what it had. ``select`` gives the targets for one tick with the fallbacks: no joint
command yet ⇒ the initial pose (the stand pose in the sim); none within ``joint_cmd_timeout_s``
⇒ the last target is held; no thrust command within ``thrust_cmd_timeout_s`` (or never) ⇒
speed 0. Controllers that commanded and then fell silent for ``controller_lost_s`` (killed, or
the bus between them and the plant gone) get the e-stop's controlled stop, engaged by the inbox
itself (``controller_lost``); the next joint command in sequence releases it, and the targets
come back as after an operator's release. A plant that has lost its Zenoh router, through
which operators reach it, gets the same stop (``on_router``, ``router_lost``) until the router
is back. An operator's e-stop in the meantime takes either over: then only an operator's
release ends it.

The e-stop is a controlled stop: thrust 0 at once, the joints ramped to the e-stop pose and held,
a release back through the stand pose (:mod:`shared.estop`: the phases, the ramps, the pose).
Ramps count ticks (``select`` calls), so lockstep stays deterministic. Pure Python/numpy: ticks
only, no clocks.

A fall (``sim.safety.fall``, :class:`shared.fall.FallDetector`, fed by :meth:`observe` with
every state the plant steps to) latches a fault until :meth:`reset`: thrust 0 from the next
tick, as for the e-stop (``Selection.estop``, so the state reports it and the controllers
stand down), every command refused, and the joint targets held at the joint angles MEASURED in
the state that declared it, clipped to the limits. Held, not limp: the held pose is where the
legs already are (no servo error, so no motion), a limp leg would fold under the body onto its
propeller at the knee, and the same holding targets serve a plant whose servos cannot go
torque-free. The e-stop may still be engaged or released meanwhile; it takes over again only
after the reset.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from shared.bus import DropCounter
from shared.config.robot import ThrusterParams
from shared.config.sim import SafetyConfig
from shared.estop import ESTOP_PHASES, STOPPED_PHASES, EStopPhase, Ramp, estop_pose, ramp_ticks
from shared.fall import FallDetector
from shared.messages import EStop, JointCommand, RobotState, ThrustCommand
from shared.ticks import Due
from shared.topics import CMD_JOINTS, CMD_THRUST

if TYPE_CHECKING:
    from shared.robot import RobotModel

FloatArray = npt.NDArray[np.float64]
_LIMIT_TOL = 1e-9
_SOLVER_TOL = 1e-3  # a QP solution may overshoot f_max by its tolerance: taken, then clamped


class Verdict(Enum):
    """What the inbox did with a command."""

    ACCEPTED = "accepted"  # held; answers its tick
    REFUSED = "refused"  # answers its tick, content refused (counted)
    IGNORED = "ignored"  # stale or from the future: not an answer (counted)


@dataclass(frozen=True)
class Selection:
    """The targets for one tick, and how old the commands behind them are (-1: none)."""

    joint_target_rad: FloatArray
    prop_speed_rad_s: FloatArray
    joint_age_ticks: int
    thrust_age_ticks: int
    estop: bool
    joint_timed_out: bool
    thrust_timed_out: bool
    fault: bool = False  # a fall was declared: thrust 0 and the joints held until the reset


class CommandInbox:
    """Latest valid joint and thrust commands of one plant, and the e-stop state."""

    def __init__(
        self,
        *,
        joint_lower_rad: FloatArray,
        joint_upper_rad: FloatArray,
        stand_rad: FloatArray,
        thruster: ThrusterParams,
        safety: SafetyConfig,
        control_hz: int,
        drops: DropCounter,
        lockstep: bool,
        every_ticks: dict[str, int] | None = None,
        initial_rad: FloatArray | None = None,
        estop_rad: FloatArray | None = None,
        fall: FallDetector | None = None,
    ) -> None:
        """Limits from the URDF and thruster params; timeouts and ramps converted to ticks.

        ``every_ticks`` (lockstep): topic name -> period of the scheduled commands on it; a
        command for a tick that is not due is ignored, since it would race the plant.
        ``initial_rad``: the target before any joint command (default ``stand_rad``);
        ``estop_rad``: the e-stop pose (default ``stand_rad``; see :func:`estop_pose`);
        ``fall``: the fall detector :meth:`observe` feeds (None: no fall detection).
        """
        self._lower, self._upper = joint_lower_rad, joint_upper_rad
        self._stand = np.array(stand_rad, dtype=np.float64)
        self._initial = self._stand if initial_rad is None else np.array(initial_rad, np.float64)
        self._estop_pose = self._stand if estop_rad is None else np.array(estop_rad, np.float64)
        self._estop_ticks = max(1, round(safety.estop_ramp_s * control_hz))
        self._estop_step = safety.estop_max_joint_speed_rad_s / control_hz
        self._resume_ticks = max(1, round(safety.estop_resume_s * control_hz))
        self._thr = thruster
        self._joint_timeout = max(1, round(safety.joint_cmd_timeout_s * control_hz))
        self._thrust_timeout = max(1, round(safety.thrust_cmd_timeout_s * control_hz))
        self._lost_ticks = max(1, round(safety.controller_lost_s * control_hz))
        self._lost_s = safety.controller_lost_s
        self._drops = drops
        self._lockstep = lockstep
        self._every = dict(every_ticks or {}) if lockstep else {}
        self.estop_reason = ""
        self.estop = False  # the e-stop is engaged (the operator's, or ``controller_lost``)
        self.controller_lost = False  # engaged by the inbox: the controllers fell silent
        self.controller_lost_stops = 0  # how often, since the plant started
        self.router_lost = False  # engaged by the inbox: no router, so no operator reaches us
        self.router_lost_stops = 0
        self.estop_phase = EStopPhase.OFF
        self._ramp: Ramp | None = None
        # released: commands for earlier ticks answered an e-stop state (None: all of them, until
        # the first step after the release says which tick is the first to report it)
        self._resume_tick: int | None = 0
        self.fall = fall
        self.reset()

    def reset(self) -> None:
        """Forget every command (plant reset; the e-stop state survives a reset)."""
        self._joints: JointCommand | None = None
        self._joint_target = self._initial.copy()
        self._thrust: ThrustCommand | None = None
        self._speed = np.zeros(4)
        self._last_target = self._initial.copy()
        self._commanded = False  # a joint command was taken since the reset
        self._ramp = None
        self._resume_tick = 0
        self.fault_reason = ""  # a fall was declared (latched until this reset)
        self._fault_target = self._initial
        if self.fall is not None:
            self.fall.reset()
        if self.estop:  # the plant is back in its initial pose: hold it
            self.estop_phase = EStopPhase.HOLDING
        elif self.estop_phase is not EStopPhase.OFF:
            self.estop_phase = EStopPhase.WAITING

    @property
    def estop_rad(self) -> FloatArray:
        """The e-stop pose (12,) [rad] (a copy)."""
        return self._estop_pose.copy()

    @property
    def stand_rad(self) -> FloatArray:
        """The stand pose (12,) [rad] (a copy): where a release returns."""
        return self._stand.copy()

    def estop_gauges(self) -> dict[str, float]:
        """Health gauges: ``estop_engaged`` (0/1), ``estop_phase`` (index in :class:`EStopPhase`),
        ``controller_lost`` / ``router_lost`` (0/1: the engagement is the inbox's own, and why),
        ``controller_lost_stops`` / ``router_lost_stops`` (such engagements since the start)."""
        return {
            "estop_engaged": float(self.estop),
            "controller_lost": float(self.controller_lost),
            "controller_lost_stops": float(self.controller_lost_stops),
            "router_lost": float(self.router_lost),
            "router_lost_stops": float(self.router_lost_stops),
            "estop_phase": float(ESTOP_PHASES.index(self.estop_phase)),
        }

    def estop_detail(self) -> str:
        """What the e-stop is doing while it owns the joint targets, for the plant's health.

        "" otherwise: once back at the stand pose after a release, the plant holds it as it
        does before any command, until the controllers' commands come (``estop_gauges``
        still tells the phase).
        """
        if self.estop:
            return f"e-stop engaged ({self.estop_reason}): {self.estop_phase.value}"
        if self.estop_phase in STOPPED_PHASES:
            return f"e-stop released: {self.estop_phase.value}"
        return ""

    def observe(self, state: RobotState) -> bool:
        """Feed the state the plant stepped to to the fall detector; True when it declares a
        fall on this state (the fault is then latched: :meth:`on_fault`)."""
        if self.fall is None or not self.fall.update(state):
            return False
        self.on_fault(self.fall.reason, state.joint_pos_rad)
        return True

    def on_fault(self, reason: str, joint_pos_rad: Sequence[float]) -> None:
        """Latch a fault until :meth:`reset`: thrust 0, the joint targets held at
        ``joint_pos_rad`` (clipped to the limits), every command refused."""
        if self.fault_reason:
            return
        self.fault_reason = reason or "fault"
        q = np.asarray(joint_pos_rad, dtype=np.float64)
        self._fault_target = np.clip(q, self._lower, self._upper)
        self._joints, self._thrust, self._speed = None, None, np.zeros(4)

    def fault_gauges(self) -> dict[str, float]:
        """Health gauge ``fault`` (0/1): a fall was declared and the plant holds until a reset."""
        return {"fault": float(bool(self.fault_reason))}

    def _sequence(self, topic: str, tick: int, held: int, now: int) -> bool:
        if tick > now:
            self._drops.count(topic, "future_tick", f"tick {tick} > current {now}")
            return False
        if tick < held or (self._lockstep and tick < now):
            self._drops.count(topic, "stale", f"tick {tick} (holding {held}, now {now})")
            return False
        every = self._every.get(topic, 1)
        if tick % every:
            self._drops.count(topic, "not_due", f"tick {tick}, scheduled every {every}")
            return False
        return True

    def on_joints(self, cmd: JointCommand, now_tick: int) -> Verdict:
        """Take a JointCommand received while the plant is at ``now_tick``."""
        held = self._joints.tick if self._joints is not None else -1
        if not self._sequence(CMD_JOINTS.name, cmd.tick, held, now_tick):
            return Verdict.IGNORED
        if self.fault_reason:
            self._drops.count(CMD_JOINTS.name, "fault", f"tick {cmd.tick}: {self.fault_reason}")
            return Verdict.REFUSED
        if self.controller_lost:  # they are back: release, as an operator would
            self._release()
        if self.estop_phase is not EStopPhase.OFF and self._refuse(CMD_JOINTS.name, cmd.tick):
            return Verdict.REFUSED
        q = np.asarray(cmd.joint_pos_rad, dtype=np.float64)
        bad = (q < self._lower - _LIMIT_TOL) | (q > self._upper + _LIMIT_TOL)
        if bad.any():
            self._drops.count(CMD_JOINTS.name, "out_of_range", f"joints {np.flatnonzero(bad)}")
            return Verdict.REFUSED
        self._joints, self._joint_target = cmd, q
        self._commanded = True
        return Verdict.ACCEPTED

    def on_thrust(self, cmd: ThrustCommand, now_tick: int) -> Verdict:
        """Take a ThrustCommand received while the plant is at ``now_tick``."""
        held = self._thrust.tick if self._thrust is not None else -1
        if not self._sequence(CMD_THRUST.name, cmd.tick, held, now_tick):
            return Verdict.IGNORED
        if self.fault_reason:
            self._drops.count(CMD_THRUST.name, "fault", f"tick {cmd.tick}: {self.fault_reason}")
            return Verdict.REFUSED
        if self.estop_phase is not EStopPhase.OFF and self._refuse(CMD_THRUST.name, cmd.tick):
            return Verdict.REFUSED
        thr = self._thr
        f = np.asarray(cmd.thrust_n, dtype=np.float64)
        v = np.asarray(cmd.prop_speed_rad_s, dtype=np.float64)
        if (f > thr.f_max_n * (1 + _SOLVER_TOL)).any() or (
            v > thr.v_max_rad_s * (1 + _SOLVER_TOL)
        ).any():
            self._drops.count(CMD_THRUST.name, "out_of_range", f"thrust {f} N, speed {v} rad/s")
            return Verdict.REFUSED
        mismatch = np.abs(thr.c_f_n_s2_per_rad2 * v * v - f)
        if (mismatch > 0.01 * np.maximum(f, 1.0)).any():
            self._drops.count(CMD_THRUST.name, "inconsistent", f"f {f} != c_f v^2 for v {v}")
            return Verdict.REFUSED
        self._thrust, self._speed = cmd, np.minimum(v, thr.v_max_rad_s)
        return Verdict.ACCEPTED

    def _refuse(self, topic: str, tick: int) -> bool:
        """While the e-stop is not off: refuse (and count) a command it does not take."""
        if self.estop_phase in STOPPED_PHASES:
            self._drops.count(topic, "estop", f"tick {tick}: {self.estop_phase.value}")
            return True
        if self._resume_tick is None or tick < self._resume_tick:
            self._drops.count(topic, "estop", f"tick {tick} answers an e-stop state")
            return True
        return False

    def on_estop(self, msg: EStop) -> None:
        """Engage (thrust 0, ramp to the e-stop pose) or release (back through the stand pose)."""
        if msg.engaged:
            self.estop_reason = msg.reason or "engaged"
            was_engaged, self.controller_lost, self.router_lost = self.estop, False, False
            if was_engaged:
                return
            self._engage()
            return
        self._release()

    def on_router(self, connected: bool) -> None:
        """The plant lost its router (the controlled stop, unless one is engaged already) or has
        one again (released, if the stop was for the router)."""
        if not connected and not self.estop:
            self.estop_reason = "router lost: no operator can reach the robot"
            self._engage()
            self.router_lost = True
            self.router_lost_stops += 1
        elif connected and self.router_lost:
            self._release()

    def _engage(self) -> None:
        """Thrust 0, every command forgotten, the targets to the e-stop pose."""
        self.estop = True
        self._joints, self._thrust, self._speed = None, None, np.zeros(4)
        moves = self._commanded and not np.array_equal(self._last_target, self._estop_pose)
        self._ramp = self._ramp_to(self._estop_pose) if moves else None
        self.estop_phase = EStopPhase.RAMPING if self._ramp else EStopPhase.HOLDING

    def _release(self) -> None:
        """Back through the stand pose to the controllers' commands (nothing if not engaged)."""
        if not self.estop:
            return
        self.estop, self.estop_reason, self._resume_tick = False, "", None
        self.controller_lost = self.router_lost = False
        ramp = self._ramp
        heading_home = (
            ramp is not None and ramp.end is not None and np.array_equal(ramp.end, self._stand)
        )
        if (
            self._commanded
            and not heading_home
            and not np.array_equal(self._last_target, self._stand)
        ):
            self._ramp = self._ramp_to(self._stand)
        if self._ramp is not None:
            self.estop_phase = EStopPhase.RETURNING
        else:
            self.estop_phase = EStopPhase.WAITING

    def _ramp_to(self, end: FloatArray) -> Ramp:
        start = self._last_target.copy()
        return Ramp(start, end, ramp_ticks(start, end, self._estop_ticks, self._estop_step))

    def _estop_target(self, tick: int) -> FloatArray:
        """The joint target of ``tick`` while the e-stop phase is not OFF (advances it)."""
        phase = self.estop_phase
        if phase is EStopPhase.WAITING and self._joints is not None:
            self._ramp = Ramp(self._last_target.copy(), None, self._resume_ticks)
            phase = self.estop_phase = EStopPhase.RESUMING
        if self._ramp is None:
            return self._last_target
        target, done = self._ramp.at(tick, self._joint_target)
        if done:
            self._ramp = None
            if phase is EStopPhase.RAMPING:
                self.estop_phase = EStopPhase.HOLDING
            elif phase is EStopPhase.RETURNING:
                self.estop_phase = EStopPhase.WAITING
            elif phase is EStopPhase.RESUMING:
                self.estop_phase = EStopPhase.OFF
        return target

    def select(self, tick: int) -> Selection:
        """The joint targets and prop speeds to apply for the step after state ``tick``."""
        j_age = tick - self._joints.tick if self._joints is not None else -1
        t_age = tick - self._thrust.tick if self._thrust is not None else -1
        joint_out = j_age > self._joint_timeout
        thrust_out = t_age > self._thrust_timeout
        if self.fault_reason:
            self._last_target = self._fault_target
            return Selection(self._fault_target, np.zeros(4), -1, -1, True, False, False, True)
        if j_age > self._lost_ticks and not self.estop:
            self.estop_reason = f"controller lost: no joint command for {self._lost_s:g} s"
            self._engage()
            self.controller_lost = True
            self.controller_lost_stops += 1
        if self.estop_phase is not EStopPhase.OFF:
            return self._select_estop(tick, j_age, t_age, joint_out, thrust_out)
        target = self._joint_target
        speed = self._speed if t_age >= 0 and not thrust_out else np.zeros(4)
        t_age = -1 if thrust_out else t_age
        self._last_target = target
        return Selection(target, speed, j_age, t_age, False, joint_out, thrust_out)

    def _select_estop(
        self, tick: int, j_age: int, t_age: int, joint_out: bool, thrust_out: bool
    ) -> Selection:
        target = self._estop_target(tick)
        self._last_target = target
        if self.estop_phase in STOPPED_PHASES:
            return Selection(target, np.zeros(4), j_age, -1, True, joint_out, thrust_out)
        if self._resume_tick is None:  # the state after this step is the first to report it
            self._resume_tick = tick + 1
        speed = self._speed if t_age >= 0 and not thrust_out else np.zeros(4)
        t_age = -1 if thrust_out else t_age
        return Selection(target, speed, j_age, t_age, False, joint_out, thrust_out)


def speed_for_thrust(thruster: ThrusterParams, thrust_n: FloatArray) -> FloatArray:
    """Prop speeds v = sqrt(f / c_f) for thrusts ``thrust_n`` (tests and tools)."""
    f = np.clip(np.asarray(thrust_n, dtype=np.float64), 0.0, thruster.f_max_n)
    return np.asarray(np.sqrt(f / thruster.c_f_n_s2_per_rad2), dtype=np.float64)


def plant_inbox(
    model: RobotModel,
    *,
    stand_rad: FloatArray,
    thruster: ThrusterParams,
    safety: SafetyConfig,
    control_hz: int,
    drops: DropCounter,
    due: Sequence[Due] | None,
    initial_rad: FloatArray | None = None,
    stand_height_m: float | None = None,
) -> CommandInbox:
    """The one way a plant (sim, hardware, the in-process chain) builds its command inbox.

    Joint limits come from the robot model; ``due`` is the lockstep schedule
    (:func:`shared.ticks.schedule`), or None for a plant on the wall clock; ``initial_rad``
    the target before any joint command (default: the stand pose); ``stand_height_m``: the
    base height of the stand pose, for the fall detector (``safety.fall``, in lockstep only
    with ``in_lockstep``; None: none).
    """
    fall = None
    detect = safety.fall.enabled and (due is None or safety.fall.in_lockstep)
    if stand_height_m is not None and detect:
        fall = FallDetector(safety.fall, stand_height_m, control_hz)
    return CommandInbox(
        joint_lower_rad=model.joint_lower_rad,
        joint_upper_rad=model.joint_upper_rad,
        stand_rad=stand_rad,
        thruster=thruster,
        safety=safety,
        control_hz=control_hz,
        drops=drops,
        lockstep=due is not None,
        every_ticks=None if due is None else {d.topic: d.every_ticks for d in due},
        initial_rad=initial_rad,
        estop_rad=estop_pose(model, stand_rad, safety),
        fall=fall,
    )
