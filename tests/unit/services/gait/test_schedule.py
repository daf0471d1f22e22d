"""Gait timing (services/gait/schedule.py) and the shipped trot and cat patterns."""

from __future__ import annotations

import numpy as np
import pytest

from services.gait.schedule import PhaseClock, Timing, leg_phases, stance_flags, swing_progress
from shared.config import load_stack
from shared.config.gait import GaitParams
from shared.layout import LEGS

CFG = load_stack().gait
FL, FR, RL, RR = (LEGS.index(n) for n in ("FL", "FR", "RL", "RR"))


def _flags(timing: Timing, global_phase: float) -> list[bool]:
    return [bool(s) for s in stance_flags(leg_phases(global_phase, timing), timing)]


@pytest.mark.parametrize("name", ["trot", "cat"])
def test_diagonal_pairs_in_antiphase(name: str) -> None:
    timing = Timing.of(CFG.gaits[name])
    assert timing.duty_factor == 0.5
    # Hand-written table: FL+RR stance in the first half cycle, FR+RL in the second.
    assert _flags(timing, 0.0) == [True, False, False, True]
    assert _flags(timing, 0.25) == [True, False, False, True]
    assert _flags(timing, 0.49) == [True, False, False, True]
    assert _flags(timing, 0.5) == [False, True, True, False]
    assert _flags(timing, 0.75) == [False, True, True, False]
    assert _flags(timing, 0.99) == [False, True, True, False]
    for g in np.linspace(0.0, 1.0, 101, endpoint=False):
        f = _flags(timing, float(g))
        assert f[FL] == f[RR] and f[FR] == f[RL] and f[FL] != f[FR]


def test_trot_and_cat_timing_and_width() -> None:
    trot, cat = CFG.gaits["trot"], CFG.gaits["cat"]
    assert cat.frequency_hz == 1.5  # the paper's cat gait
    assert Timing.of(cat).period_s == pytest.approx(2.0 / 3.0)
    assert Timing.of(cat).stance_s == pytest.approx(1.0 / 3.0)
    assert cat.foot_y_m < 0.05 < trot.foot_y_m  # narrow vs normal width


def test_swing_progress_runs_zero_to_one_over_the_swing() -> None:
    timing = Timing(2.0, 0.5, (0.0, 0.5, 0.5, 0.0))
    progress = swing_progress([0.1, 0.5, 0.75, 0.999], timing)
    np.testing.assert_allclose(np.array(progress), np.array([0.0, 0.0, 0.5, 0.998]))


def test_clock_advances_with_sim_time_and_wraps() -> None:
    clock = PhaseClock(Timing(2.0, 0.5, (0.0,) * 4), t_s=10.0)
    assert not clock.advance(10.2)
    assert clock.phase == pytest.approx(0.4)
    assert not clock.advance(10.1)  # time going back moves nothing
    assert clock.phase == pytest.approx(0.4)
    assert clock.advance(10.55)  # crosses 1.0
    assert clock.phase == pytest.approx(0.1)


def test_switch_rescales_the_leftover_phase() -> None:
    clock = PhaseClock(Timing(2.0, 0.5, (0.0,) * 4), t_s=0.0)
    assert clock.advance(0.51)  # 0.01 s into a new cycle at 2 Hz: phase 0.02
    clock.switch(Timing(1.0, 0.5, (0.0,) * 4))
    assert clock.phase == pytest.approx(0.01)  # the same 0.01 s at 1 Hz


def test_offsets_above_the_duty_factor_are_rejected() -> None:
    with pytest.raises(ValueError, match="mid-swing"):
        GaitParams(frequency_hz=1.0, duty_factor=0.5, phase_offsets=(0, 0.6, 0, 0), foot_y_m=0.1)
