"""Gait timing: the global phase clock, per-leg phases, stance/swing flags.

A gait cycle lasts ``period_s = 1 / frequency_hz``. The global phase runs in [0, 1) and wraps
once per cycle; leg ``i`` has phase ``frac(global + offset_i)`` and is in stance while that phase
is below the duty factor. The stance part of a leg's cycle is therefore ``[0, duty)`` and its
swing part ``[duty, 1)``. Leg order follows ``shared.layout.LEGS``.

Pure: time comes in as the plant's sim time (``t_s``), never from a clock. Per-leg values are
Python lists (4 floats): at four legs that beats numpy's per-call overhead on every tick.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from shared.config.gait import GaitParams


@dataclass(frozen=True, slots=True)
class Timing:
    """The timing part of a gait: frequency [Hz], duty factor, per-leg phase offsets."""

    frequency_hz: float
    duty_factor: float
    phase_offsets: tuple[float, ...]

    @classmethod
    def of(cls, params: GaitParams) -> Timing:
        """The timing of a configured gait."""
        return cls(params.frequency_hz, params.duty_factor, tuple(params.phase_offsets))

    @property
    def period_s(self) -> float:
        """One full cycle [s]."""
        return 1.0 / self.frequency_hz

    @property
    def stance_s(self) -> float:
        """Stance duration of one leg [s]."""
        return self.duty_factor / self.frequency_hz

    @property
    def swing_s(self) -> float:
        """Swing duration of one leg [s]."""
        return (1.0 - self.duty_factor) / self.frequency_hz


def leg_phases(global_phase: float, timing: Timing) -> list[float]:
    """Phase of each leg (4) within its own cycle, in [0, 1)."""
    return [(global_phase + offset) % 1.0 for offset in timing.phase_offsets]


def stance_flags(phases: Sequence[float], timing: Timing) -> list[bool]:
    """True where the leg is in stance (phase below the duty factor), per leg."""
    duty = timing.duty_factor
    return [phase < duty for phase in phases]


def swing_progress(phases: Sequence[float], timing: Timing) -> list[float]:
    """Progress through the swing per leg: 0 at lift-off and 1 at touch-down (0 in stance)."""
    duty = timing.duty_factor
    swing = 1.0 - duty
    return [min(max((phase - duty) / swing, 0.0), 1.0) for phase in phases]


class PhaseClock:
    """Accumulates the global phase from sim time at the current gait's frequency.

    ``advance(t_s)`` moves the phase by ``frequency * (t_s - t_prev)`` and returns True when it
    crosses 1 (a cycle boundary); the leftover is carried into the new cycle. A gait switch
    (:meth:`switch`) is meant to be called right at such a boundary, so a new gait or frequency
    always starts at (nearly) phase 0, never mid-stride.
    """

    def __init__(self, timing: Timing, t_s: float) -> None:
        self.timing = timing
        self.phase = 0.0
        self._t_s = t_s

    def advance(self, t_s: float) -> bool:
        """Move to sim time ``t_s`` (a step back counts as zero); True if a cycle wrapped."""
        dt = max(t_s - self._t_s, 0.0)
        self._t_s = max(t_s, self._t_s)
        phase = self.phase + dt * self.timing.frequency_hz
        self.phase = phase % 1.0
        return phase >= 1.0

    def switch(self, timing: Timing) -> None:
        """Continue with ``timing``; the phase already into this cycle is rescaled in time."""
        self.phase = (self.phase * timing.frequency_hz / self.timing.frequency_hz) % 1.0
        self.timing = timing
