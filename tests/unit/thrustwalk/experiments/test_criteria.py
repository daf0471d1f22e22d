"""The push-recovery criterion (thrustwalk.experiments.criteria) on hand-made roll traces."""

from __future__ import annotations

import math

import numpy as np
import pytest

from thrustwalk.experiments.criteria import (
    RECOVERY_BAND_DEG,
    RECOVERY_HOLD_S,
    PushOutcome,
    judge_push,
    success_rate,
)

DT = 0.002


def trace(points: list[tuple[float, float]], end_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Piecewise-linear roll [deg] through ``points`` (t_s, deg), sampled at 500 Hz to end_s."""
    t = np.arange(0.0, end_s + DT / 2, DT)
    ts, degs = zip(*points, strict=True)
    return t, np.radians(np.interp(t, ts, degs))


def test_never_leaving_the_band_is_recovered_at_once() -> None:
    t, roll = trace([(0, 2.0), (5.5, -2.0)], 5.5)
    out = judge_push(t, roll, onset_s=2.0, fall_time_s=None)
    assert out.recovered and not out.fell
    assert out.recovery_time_s == 0.0
    assert out.max_roll_deg == pytest.approx(2.0)  # the -2° at the end


def test_recovery_time_counts_from_the_onset_to_the_last_band_entry() -> None:
    band = RECOVERY_BAND_DEG
    t, roll = trace([(0, 0), (2.0, 0), (2.5, 20), (3.0, band - 1), (5.5, 0)], 5.5)
    out = judge_push(t, roll, onset_s=2.0, fall_time_s=None)
    assert out.recovered
    # |roll| falls below the band between 2.5 s (20°) and 3.0 s (band - 1°) at 20 - 21 x / 0.5 = band
    crossing = 2.5 + 0.5 * (20 - band) / (20 - (band - 1))
    assert out.recovery_time_s == pytest.approx(crossing - 2.0, abs=2 * DT)
    assert out.max_roll_deg == pytest.approx(20.0, abs=0.05)
    assert out.pre_push_max_roll_deg == 0.0


def test_a_return_shorter_than_the_hold_is_not_a_recovery() -> None:
    end = 4.0
    back = end - RECOVERY_HOLD_S / 2  # in the band for only half the hold
    t, roll = trace([(0, 0), (2.0, 0), (2.5, 30), (back - 0.01, 30), (back, 0), (end, 0)], end)
    out = judge_push(t, roll, onset_s=2.0, fall_time_s=None)
    assert not out.recovered and out.recovery_time_s is None and not out.fell


def test_a_fall_is_never_a_recovery_even_if_roll_looks_fine() -> None:
    t, roll = trace([(0, 0), (5.5, 0)], 5.5)
    out = judge_push(t, roll, onset_s=2.0, fall_time_s=3.1)
    assert out == PushOutcome(
        fell=True,
        recovered=False,
        recovery_time_s=None,
        max_roll_deg=0.0,
        fall_time_s=3.1,
        pre_push_max_roll_deg=0.0,
    )


def test_the_band_is_symmetric_and_the_pre_push_gait_is_reported() -> None:
    t, roll = trace([(0, 0), (1.0, -6.0), (2.0, 0), (2.4, -25), (2.9, 0), (5.5, 0)], 5.5)
    out = judge_push(t, roll, onset_s=2.0, fall_time_s=None)
    assert out.recovered and out.max_roll_deg == pytest.approx(25.0, abs=0.05)
    assert out.pre_push_max_roll_deg == pytest.approx(6.0, abs=0.05)


def test_mismatched_arrays_are_refused() -> None:
    with pytest.raises(ValueError, match="equal 1-d"):
        judge_push(np.zeros(3), np.zeros(4), onset_s=0.0, fall_time_s=None)


def test_success_rate() -> None:
    ok = PushOutcome(False, True, 0.5, 10.0, None, 1.0)
    bad = PushOutcome(True, False, None, 60.0, 3.0, 1.0)
    assert success_rate([ok, bad, ok, ok]) == 0.75
    assert success_rate([]) == 0.0
    assert math.isclose(RECOVERY_HOLD_S, 0.5)
