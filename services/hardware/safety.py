"""The hardware plant's own safety layer, between the command inbox and the drivers. Pure.

``shared.inbox.CommandInbox`` (shared with the simulator) has already refused malformed,
out-of-range and out-of-sequence commands and applied the command timeouts (no JointCommand:
hold; no ThrustCommand: speed 0). On top of that, every tick, :class:`Supervisor`:

* arming: thrust is zero unless armed; arming needs an explicit request with no fault and the
  e-stop released, and only thrust commands for ticks at or after the arming tick count (a
  command sent before the arm does not spin the props);
* disarms on the e-stop and on any fault (link loss of either device, a servo hardware error,
  outputs that do not follow); a disarm is latched: thrust comes back only after a new arm;
* the shutdown hold freezes the goal positions where they are; under the e-stop the goals
  follow the inbox's controlled stop (its ramp to the e-stop pose, shared with the simulator);
* joint goals are clipped to the URDF limits minus a margin and move at most
  ``max_joint_speed_rad_s``, which also ramps the start from wherever the legs are.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from shared.config.hardware import HardwareSafetyConfig
from shared.inbox import Selection

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Decision:
    """What to send this tick."""

    joint_goal_rad: FloatArray  # (12,)
    prop_speed_rad_s: FloatArray  # (4,) commanded rotor speed (zeros unless live)
    thrust_live: bool


class Supervisor:
    """Arming state, fault and e-stop gating, joint limits and rate limits (module docstring)."""

    def __init__(
        self,
        cfg: HardwareSafetyConfig,
        *,
        joint_lower_rad: FloatArray,
        joint_upper_rad: FloatArray,
        control_dt_s: float,
        initial_goal_rad: FloatArray,
        v_max_rad_s: float,
    ) -> None:
        """Limits from the URDF, the start pose (the measured joints), the rotor speed cap."""
        self.lower = np.asarray(joint_lower_rad) + cfg.soft_limit_margin_rad
        self.upper = np.asarray(joint_upper_rad) - cfg.soft_limit_margin_rad
        self.max_step_rad = cfg.max_joint_speed_rad_s * control_dt_s
        self.v_max_rad_s = v_max_rad_s
        self.goal = np.clip(np.asarray(initial_goal_rad, dtype=np.float64), self.lower, self.upper)
        self.armed = False
        self.arm_tick = 0
        self.reason = "not armed yet"  # why thrust is off (when not armed)
        self.holding = False  # shutdown: freeze the pose regardless of commands
        self._generation = 0

    # -- arming ----------------------------------------------------------------------------

    def why_not_arm(self, faults: list[str], estop: bool) -> str:
        """The reason arming is refused now, or "" if it may proceed."""
        if estop:
            return "e-stop engaged: release it first"
        if self.holding:
            return "shutting down"
        if faults:
            return "fault: " + "; ".join(faults)
        return ""

    def begin_arm(self) -> int:
        """Token for :meth:`finish_arm`; a disarm in between voids it."""
        return self._generation

    def finish_arm(self, token: int, tick: int) -> bool:
        """Armed from ``tick`` on, unless something disarmed since :meth:`begin_arm`."""
        if token != self._generation:
            return False
        self.armed, self.arm_tick, self.reason = True, tick, ""
        return True

    def disarm(self, reason: str) -> bool:
        """Disarm (latched); True if it was armed."""
        was = self.armed
        self._generation += 1
        self.armed, self.reason = False, reason
        return was

    # -- every tick ------------------------------------------------------------------------

    def step(self, sel: Selection, tick: int, faults: list[str]) -> Decision:
        """Goals and rotor speeds for this tick from the inbox's selection."""
        if faults and self.armed:
            self.disarm("fault: " + "; ".join(faults))
        if sel.estop and self.armed:
            self.disarm("e-stop")
        if not self.holding:
            target = np.clip(sel.joint_target_rad, self.lower, self.upper)
            self.goal = self.goal + np.clip(
                target - self.goal, -self.max_step_rad, self.max_step_rad
            )
        command_tick = tick - sel.thrust_age_ticks
        live = (
            self.armed
            and not sel.estop
            and not faults
            and sel.thrust_age_ticks >= 0
            and command_tick >= self.arm_tick
        )
        speed = np.clip(sel.prop_speed_rad_s, 0.0, self.v_max_rad_s) if live else np.zeros(4)
        return Decision(self.goal.copy(), np.asarray(speed, dtype=np.float64), live)
