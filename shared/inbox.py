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
  race the plant and break determinism).

A refused command still ANSWERS its tick (the sender did reply, so lockstep goes on), but the
plant keeps what it had. ``select`` gives the targets for one tick with the fallbacks: no joint
command yet ⇒ the stand pose; none within ``joint_cmd_timeout_s`` ⇒ the last target is held;
no thrust command within ``thrust_cmd_timeout_s`` (or never) ⇒ speed 0; e-stop ⇒ the pose at
engagement and thrust 0. Pure Python/numpy: ticks only, no clocks.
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
from shared.messages import EStop, JointCommand, ThrustCommand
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
    ) -> None:
        """Limits from the URDF and thruster params; timeouts converted to ticks.

        ``every_ticks`` (lockstep): topic name -> period of the scheduled commands on it; a
        command for a tick that is not due is ignored, since it would race the plant.
        """
        self._lower, self._upper = joint_lower_rad, joint_upper_rad
        self._stand = np.array(stand_rad, dtype=np.float64)
        self._thr = thruster
        self._joint_timeout = max(1, round(safety.joint_cmd_timeout_s * control_hz))
        self._thrust_timeout = max(1, round(safety.thrust_cmd_timeout_s * control_hz))
        self._drops = drops
        self._lockstep = lockstep
        self._every = dict(every_ticks or {}) if lockstep else {}
        self.estop_reason = ""
        self.reset()

    def reset(self) -> None:
        """Forget every command (plant reset; the e-stop state survives a reset)."""
        self._joints: JointCommand | None = None
        self._joint_target = self._stand.copy()
        self._thrust: ThrustCommand | None = None
        self._speed = np.zeros(4)
        self._hold: FloatArray | None = None
        self._last_target = self._stand.copy()

    @property
    def estop(self) -> bool:
        """Whether the e-stop is engaged."""
        return self._hold is not None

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
        q = np.asarray(cmd.joint_pos_rad, dtype=np.float64)
        bad = (q < self._lower - _LIMIT_TOL) | (q > self._upper + _LIMIT_TOL)
        if bad.any():
            self._drops.count(CMD_JOINTS.name, "out_of_range", f"joints {np.flatnonzero(bad)}")
            return Verdict.REFUSED
        self._joints, self._joint_target = cmd, q
        return Verdict.ACCEPTED

    def on_thrust(self, cmd: ThrustCommand, now_tick: int) -> Verdict:
        """Take a ThrustCommand received while the plant is at ``now_tick``."""
        held = self._thrust.tick if self._thrust is not None else -1
        if not self._sequence(CMD_THRUST.name, cmd.tick, held, now_tick):
            return Verdict.IGNORED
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

    def on_estop(self, msg: EStop) -> None:
        """Engage (hold the current target, thrust 0) or release the e-stop."""
        if msg.engaged:
            if self._hold is None:
                self._hold = self._last_target.copy()
            self.estop_reason = msg.reason or "engaged"
        else:
            self._hold, self.estop_reason = None, ""

    def select(self, tick: int) -> Selection:
        """The joint targets and prop speeds to apply for the step after state ``tick``."""
        j_age = tick - self._joints.tick if self._joints is not None else -1
        t_age = tick - self._thrust.tick if self._thrust is not None else -1
        joint_out = j_age > self._joint_timeout
        thrust_out = t_age > self._thrust_timeout
        if self._hold is not None:
            target, speed, t_age = self._hold, np.zeros(4), -1
        else:
            target = self._joint_target
            speed = self._speed if t_age >= 0 and not thrust_out else np.zeros(4)
            t_age = -1 if thrust_out else t_age
        self._last_target = target
        return Selection(target, speed, j_age, t_age, self.estop, joint_out, thrust_out)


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
) -> CommandInbox:
    """The one way a plant (sim, hardware, the in-process chain) builds its command inbox.

    Joint limits come from the robot model; ``due`` is the lockstep schedule
    (:func:`shared.ticks.schedule`), or None for a plant on the wall clock.
    """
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
    )
