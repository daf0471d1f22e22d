"""Message-level logic of the gait service: RobotState in, JointCommand + GaitPhase out.

Pure (no Zenoh): :class:`GaitLoop` owns the :class:`GaitController` and decides what a state
means for it:

* ticks: each tick is processed at most once. A repeated tick (the plant re-sends a state while
  it waits in lockstep) is answered with the same reply again, without stepping the core; a
  tick lower than the last one is a plant reset, which restarts the schedule from the stand.
* e-stop (``control/estop``, released on ``control/estop/release``, or ``RobotState.estop``):
  the joint targets are held at the last pose (:meth:`GaitController.hold_output`) and the
  schedule is frozen. The plant's inbox ignores them meanwhile and takes the legs to its e-stop
  pose; it reports ``RobotState.estop`` until it is back at the stand pose after the release.
  So once the plant has reported the e-stop, the gait restarts its cycle from the stand pose
  on release (its first commands are the stand, and walking resumes after ``start_delay_s``);
  a gait that saw only ``control/estop`` (the plant did not stop) restarts standing on the
  held pose.
* ``control/gait``: a new gait / velocity request, applied at the next cycle boundary.

The replies are built from the controller's tuples (Python floats and bools, what the messages
hold) on copies of two valid messages. That skips the messages' ``__post_init__``, whose
field-by-field loop costs more than the rest of building them; its one check, that every float
is finite, is made here on all of a reply's floats at once, raising the same ValueError.
"""

from __future__ import annotations

import copy
import math
from typing import NamedTuple

import msgspec

from services.gait.command import Command
from services.gait.controller import GaitController, GaitOutput, Observation
from shared.config.gait import STAND
from shared.layout import N_JOINTS, N_LEGS
from shared.messages import GaitCommand, GaitPhase, JointCommand, RobotState

_set = msgspec.structs.force_setattr
_JOINTS = JointCommand(tick=0, joint_pos_rad=(0.0,) * N_JOINTS)
_PHASE = GaitPhase(
    tick=0,
    gait=STAND,
    phase=(0.0,) * N_LEGS,
    stance=(True,) * N_LEGS,
    foot_target_body_m=(0.0,) * (3 * N_LEGS),
    cmd_vel=(0.0, 0.0, 0.0),
)


class Reply(NamedTuple):
    """What one state is answered with."""

    joints: JointCommand
    phase: GaitPhase


def command_of(msg: GaitCommand) -> Command:
    """The controller request for a ``control/gait`` message (``stand=True`` wins)."""
    if msg.stand or msg.gait == STAND:
        return Command()
    return Command(msg.gait, msg.vx_m_s, msg.vy_m_s, msg.yaw_rate_rad_s)


def observation_of(state: RobotState) -> Observation:
    """The controller's view of a state: sim time, attitude (Z-Y-X), velocities (W and B)."""
    return Observation(
        t_s=state.t_s,
        rpy_rad=state.base_rpy_rad,
        lin_vel_world_m_s=state.base_lin_vel_m_s,
        ang_vel_body_rad_s=state.base_ang_vel_rad_s,
    )


class GaitLoop:
    """Turns the message stream into replies; see the module docstring."""

    def __init__(self, controller: GaitController, initial: Command) -> None:
        self.controller = controller
        self.controller.request(initial)
        self.estop = False
        self.resets = 0
        self.unreachable_ticks = 0
        self._last_tick: int | None = None
        self._last_reply: Reply | None = None
        self._held: GaitOutput | None = None
        self._plant_stopped = False  # a state reported the e-stop while the pose was held

    def request(self, msg: GaitCommand) -> None:
        """Queue a gait / velocity request; raises ValueError for an unknown gait."""
        self.controller.request(command_of(msg))

    def set_estop(self, engaged: bool) -> None:
        """Engage or release the operator's e-stop."""
        self.estop = engaged

    @property
    def last_reply(self) -> Reply | None:
        """The most recent reply, if any."""
        return self._last_reply

    def on_state(self, state: RobotState) -> Reply:
        """The reply to ``state`` (the cached one for a tick already answered)."""
        if self._last_tick is not None and state.tick == self._last_tick:
            assert self._last_reply is not None
            return self._last_reply
        if self._last_tick is None or state.tick < self._last_tick:
            if self._last_tick is not None:
                self.resets += 1
            self.controller.restart(state.t_s)
            self._held = None
        self._last_tick = state.tick
        obs = observation_of(state)
        if self.estop or state.estop:
            out = self._hold(state.estop)
        else:
            if self._held is not None:
                self._release(state.t_s)
            out = self.controller.step(obs)
        if not all(out.ik_ok):
            self.unreachable_ticks += 1
        self._last_reply = self._reply(state.tick, out)
        return self._last_reply

    def _hold(self, plant_stopped: bool) -> GaitOutput:
        """The output to repeat while the e-stop holds: the last pose, made static."""
        if self._held is None:
            self._held, self._plant_stopped = self.controller.hold_output(), False
        self._plant_stopped = self._plant_stopped or plant_stopped
        return self._held

    def _release(self, t_s: float) -> None:
        """Restart after the e-stop: from the stand pose if the plant went there, else held."""
        assert self._held is not None
        self.controller.restart(t_s, None if self._plant_stopped else self._held.q_ik_rad)
        self._held, self._plant_stopped = None, False

    def _reply(self, tick: int, out: GaitOutput) -> Reply:
        """The messages for ``out`` (see the module docstring)."""
        q, feet = out.joint_pos_rad, out.foot_target_body_m
        phases, vel = out.leg_phase, out.velocity
        # a sum is NaN or infinite if any term is (the bounded values here cannot overflow)
        if not math.isfinite(sum(q) + sum(feet) + sum(phases) + sum(vel)):
            raise ValueError(f"gait output at tick {tick} must be finite")
        joints = copy.copy(_JOINTS)
        _set(joints, "tick", tick)
        _set(joints, "joint_pos_rad", q)
        phase = copy.copy(_PHASE)
        _set(phase, "tick", tick)
        _set(phase, "gait", out.gait)
        _set(phase, "phase", phases)
        _set(phase, "stance", out.leg_stance)
        _set(phase, "foot_target_body_m", feet)
        _set(phase, "cmd_vel", vel)
        _set(phase, "ik_ok", out.ik_ok)
        return Reply(joints, phase)
