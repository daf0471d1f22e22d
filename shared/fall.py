"""Fall detection for a plant: tilt or height beyond a limit for a hold time, latched.

The plant feeds every state it publishes (:meth:`FallDetector.update`); the detector fires when
``|roll|`` or ``|pitch|`` is above ``sim.safety.fall.max_tilt_deg``, or the base is below
``min_height_fraction`` of the stand height, on ``hold_ticks`` consecutive states, and then
stays fired (latched) until :meth:`FallDetector.reset` (the plant's reset). What the plant does
on a fall is the inbox's (:meth:`shared.inbox.CommandInbox.on_fault`).

The defaults are the evaluations' own fall criterion (``thrustwalk.metrics``: base below half
the stand height, or tilt above 60°), held for ``hold_s`` on top: the detector can only fire
after a state the evaluations already count as a fall, so it never fires in a trial they count
as recovered. Ticks only, no clocks: lockstep stays deterministic.
"""

from __future__ import annotations

import math

from shared.config.sim import FallConfig
from shared.messages import RobotState


class FallDetector:
    """Tilt/height limits held for a number of ticks, latched (see the module docstring)."""

    def __init__(self, cfg: FallConfig, stand_height_m: float, control_hz: int) -> None:
        """Limits from ``cfg`` for a robot standing at ``stand_height_m``."""
        self.enabled = cfg.enabled
        self.max_tilt_rad = math.radians(cfg.max_tilt_deg)
        self.min_height_m = cfg.min_height_fraction * stand_height_m
        self.hold_ticks = max(1, round(cfg.hold_s * control_hz))
        self.reset()

    def reset(self) -> None:
        """Clear the latch and the hold count (plant reset)."""
        self.fallen = False
        self.reason = ""
        self.tick = -1  # the tick of the state that fired it
        self._count = 0

    def update(self, state: RobotState) -> bool:
        """Take one state; True exactly once, on the state that fires the detector."""
        if self.fallen or not self.enabled:
            return False
        roll, pitch, _ = state.base_rpy_rad
        z = state.base_pos_m[2]
        tilt = max(abs(roll), abs(pitch))
        if tilt <= self.max_tilt_rad and z >= self.min_height_m:
            self._count = 0
            return False
        self._count += 1
        if self._count < self.hold_ticks:
            return False
        self.fallen, self.tick = True, state.tick
        self.reason = (
            f"fall at t={state.t_s:.3f} s (tick {state.tick}): roll {math.degrees(roll):.1f}°, "
            f"pitch {math.degrees(pitch):.1f}°, base height {z:.3f} m (limits "
            f"{math.degrees(self.max_tilt_rad):g}°, {self.min_height_m:.3f} m, held "
            f"{self.hold_ticks} ticks)"
        )
        return True
