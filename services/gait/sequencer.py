"""Which gait runs when: start delay, load preload, switches at cycle boundaries, stopping.

States: STANDING (no phase clock, every leg in stance) and WALKING (a :class:`PhaseClock` runs
one gait). Transitions, all decided on sim time:

* standing -> walking: a walking request starts a cycle at phase 0 once ``start_delay_s`` has
  passed since the (re)start and, first, ``load_ramp_s`` during which the legs that swing first
  are unloaded (:meth:`load_target`), so the servo feedforward has no step at the first lift-off.
* walking -> walking: a new gait or velocity is taken at the next cycle boundary; the phase
  clock continues at the new gait's frequency from (nearly) phase 0.
* walking -> standing: a stand request, at a cycle boundary, sets the velocity target to zero;
  the legs keep stepping (onto the stand footprint) until one whole cycle has passed at exactly
  zero commanded velocity, then the clock stops at the next boundary.
"""

from __future__ import annotations

from services.gait.command import Command, Vel3
from services.gait.schedule import PhaseClock, Timing, leg_phases
from services.gait.servo_ff import ramp_targets
from shared.config.gait import STAND, GaitConfig, GaitParams
from shared.layout import N_LEGS


class Sequencer:
    """The gait state machine of the module docstring; pure, driven by sim time."""

    def __init__(self, cfg: GaitConfig) -> None:
        self._cfg = cfg
        self.command = Command()  # what is being executed
        self.pending: Command | None = None  # what was asked for and not yet taken
        self.clock: PhaseClock | None = None  # None while standing
        self.gait: GaitParams | None = None  # the walking gait, None while standing
        self.gait_name = STAND  # the gait stepping now (kept while stopping)
        self.stopping = False
        self._still_cycle = False  # no commanded velocity since the last boundary
        self._walk_at_s = 0.0
        self._start_at_s: float | None = None
        self.restart(0.0)

    def request(self, command: Command) -> None:
        """Ask for ``command`` (validated by the caller)."""
        self.pending = command
        self._start_at_s = None

    def restart(self, t_s: float) -> None:
        """Stand from ``t_s``; a walking command in force resumes after ``start_delay_s``."""
        if not self.command.is_stand and self.pending is None:
            self.pending = self.command
        self.command = Command()
        self.clock, self.gait, self.gait_name = None, None, STAND
        self.stopping = self._still_cycle = False
        self._walk_at_s = t_s + self._cfg.start_delay_s
        self._start_at_s = None

    def velocity_target(self) -> Vel3:
        """Where the velocity ramp heads: the command within the gait's limits, or zero."""
        if self.stopping or self.gait is None:
            return (0.0, 0.0, 0.0)
        lim, yaw_lim = self.gait.max_speed_m_s, self.gait.max_yaw_rate_rad_s
        vx, vy, w = self.command.velocity()
        return min(max(vx, -lim), lim), min(max(vy, -lim), lim), min(max(w, -yaw_lim), yaw_lim)

    def note_velocity(self, is_zero: bool) -> None:
        """Tell the sequencer whether this tick's commanded velocity was exactly zero."""
        if not is_zero:
            self._still_cycle = False

    def advance(self, t_s: float) -> None:
        """Advance the phase clock to ``t_s`` and apply the transitions that are due."""
        if self.clock is None:
            self._advance_standing(t_s)
            return
        if not self.clock.advance(t_s):
            return
        if self.stopping and self._still_cycle:
            self.clock, self.gait, self.gait_name, self.stopping = None, None, STAND, False
            return
        self._still_cycle = True
        pending, self.pending = self.pending, None
        if pending is None:
            return
        self.command = pending
        self.stopping = pending.is_stand
        if not pending.is_stand:
            self.gait = self._cfg.gaits[pending.gait]
            self.gait_name = pending.gait
            self.clock.switch(Timing.of(self.gait))

    def _advance_standing(self, t_s: float) -> None:
        pending = self.pending
        if pending is None:
            return
        if pending.is_stand:
            self.command, self.pending = pending, None
            return
        if self._start_at_s is None:
            self._start_at_s = max(self._walk_at_s, t_s + self._cfg.load_ramp_s)
        if t_s >= self._start_at_s:
            self.gait = self._cfg.gaits[pending.gait]
            self.clock = PhaseClock(Timing.of(self.gait), t_s)
            self.command, self.pending, self.gait_name = pending, None, pending.gait
            self._start_at_s = None
            self.stopping = False

    def load_target(self, t_s: float) -> list[float]:
        """Where each leg's feedforward load weight heads (see :class:`LoadRamp`)."""
        if self.clock is not None:
            timing = self.clock.timing
            ramp = self._cfg.load_ramp_s * timing.frequency_hz  # as a share of the cycle
            return ramp_targets(leg_phases(self.clock.phase, timing), timing.duty_factor, ramp)
        pending, start = self.pending, self._start_at_s
        if pending is None or pending.is_stand or start is None:
            return [1.0] * N_LEGS
        if t_s < start - self._cfg.load_ramp_s - 1e-9:
            return [1.0] * N_LEGS
        timing = Timing.of(self._cfg.gaits[pending.gait])  # preload: unload the first swingers
        return ramp_targets(leg_phases(0.0, timing), timing.duty_factor, 0.0)
