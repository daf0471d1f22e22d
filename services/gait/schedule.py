"""Gait timing: the global phase clock, per-leg phases, stance/swing flags.

A gait cycle lasts ``period_s = 1 / frequency_hz``. The global phase runs in [0, 1) and wraps
once per cycle; leg ``i`` has phase ``frac(global + offset_i)`` and is in stance while that phase
is below the duty factor. The stance part of a leg's cycle is therefore ``[0, duty)`` and its
swing part ``[duty, 1)``. Leg order follows ``shared.layout.LEGS``.

Pure: time comes in as the plant's sim time (``t_s``), never from a clock.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from shared.config.gait import GaitParams

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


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


def leg_phases(global_phase: float, timing: Timing) -> FloatArray:
    """(4,) phase of each leg within its own cycle, in [0, 1)."""
    phases = np.mod(global_phase + np.asarray(timing.phase_offsets, dtype=np.float64), 1.0)
    return np.asarray(phases, dtype=np.float64)


def stance_flags(phases: FloatArray, timing: Timing) -> BoolArray:
    """(4,) True where the leg is in stance (phase below the duty factor)."""
    return np.asarray(phases < timing.duty_factor, dtype=np.bool_)


def swing_progress(phases: FloatArray, timing: Timing) -> FloatArray:
    """(4,) progress through the swing, 0 at lift-off and 1 at touch-down (0 in stance)."""
    duty = timing.duty_factor
    tau = (phases - duty) / (1.0 - duty)
    return np.asarray(np.minimum(np.maximum(tau, 0.0), 1.0), dtype=np.float64)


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
