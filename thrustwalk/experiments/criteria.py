"""What "recovered from a push" means: one definition, the same for every controller.

A push trial is judged on the roll trace from the push onset to the end of the episode:

* ``fell``: the episode's fall detector fired (``thrustwalk.metrics``: base below half the stand
  height, or |roll| or |pitch| above 60°), at any time.
* ``recovered``: not fell, AND after the onset |roll| comes back inside ``RECOVERY_BAND_DEG``
  and stays there for ``RECOVERY_HOLD_S`` before the episode ends.
* ``recovery_time_s``: from the push ONSET to the start of that final in-band stretch (0 when
  roll never left the band); the paper's "recovered at ~3.5-4 s" with the push at 2 s is 1.5-2 s
  on this clock.

Why these numbers (measured, not tuned to a result): undisturbed, the normal-width trot at
0.3 m/s had |roll| up to 5.1° with the legs alone and 1.7° with the nominal MPC at the 2.0 Hz
it was set for (8 s, after the 2 s start-up); at today's 3.0 Hz, E4 (20 s) gives 1.9° legs
only, 2.8° nominal, 1.3° CRD (docs/results/README.md). The band must contain every
controller's own undisturbed gait with margin, or the legs-only baseline could never count as
recovered: 8° is 1.5x the largest of them (2.9x at 3.0 Hz). The hold, 0.5 s, was one full
cycle of the 2 Hz trot the criterion was written for (1.5 cycles at today's 3 Hz), so a roll
oscillation that merely crosses zero does not count.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from thrustwalk.metrics import recovery_time_s

RECOVERY_BAND_DEG = 8.0
RECOVERY_HOLD_S = 0.5

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class PushOutcome:
    """The verdict on one push trial (angles in degrees, times in seconds of sim time)."""

    fell: bool
    recovered: bool
    recovery_time_s: float | None
    max_roll_deg: float
    fall_time_s: float | None
    pre_push_max_roll_deg: float  # the undisturbed gait before the onset: must sit in the band


def judge_push(
    t_s: FloatArray,
    roll_rad: FloatArray,
    *,
    onset_s: float,
    fall_time_s: float | None,
    band_deg: float = RECOVERY_BAND_DEG,
    hold_s: float = RECOVERY_HOLD_S,
) -> PushOutcome:
    """Judge one trial from its roll trace (see the module docstring)."""
    t = np.asarray(t_s, dtype=np.float64)
    roll = np.asarray(roll_rad, dtype=np.float64)
    if t.shape != roll.shape or t.ndim != 1:
        raise ValueError(f"t_s {t.shape} and roll_rad {roll.shape} must be equal 1-d arrays")
    after = t >= onset_s
    peak = float(np.abs(roll[after]).max()) if after.any() else 0.0
    before = float(np.abs(roll[~after]).max()) if (~after).any() else 0.0
    fell = fall_time_s is not None
    rec = None if fell else recovery_time_s(t, roll, onset_s, math.radians(band_deg), hold_s)
    return PushOutcome(
        fell=fell,
        recovered=rec is not None,
        recovery_time_s=None if rec is None else round(rec, 4),
        max_roll_deg=round(math.degrees(peak), 3),
        fall_time_s=fall_time_s,
        pre_push_max_roll_deg=round(math.degrees(before), 3),
    )


def success_rate(outcomes: list[PushOutcome]) -> float:
    """Fraction of trials recovered (0 for none)."""
    return sum(o.recovered for o in outcomes) / len(outcomes) if outcomes else 0.0
