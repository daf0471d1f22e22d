"""Rolling statistics: handler timings (single and batched) and the deadline-miss window."""

from __future__ import annotations

import pytest

from shared.stats import HandlerStats, MissWindow


def test_batches_count_every_message_and_record_their_mean() -> None:
    stats = HandlerStats()
    stats.record(10e-6)
    stats.record_batch(300e-6, 10)
    stats.record_batch(1.0, 0)  # an empty batch is nothing
    handled, p50, _ = stats.summary()
    assert handled == 11
    assert p50 == pytest.approx(20.0)


def test_miss_rate_is_misses_over_ticks_due_in_the_window() -> None:
    w = MissWindow(window_s=2.0, rate_hz=500.0)  # 1000 ticks due per window
    assert w.rate(0.0) == 0.0
    w.add(1.0, 1, 0)
    w.add(1.5, 1, 149)  # a 300 ms stall: one late tick, then the clock slipped
    assert w.counts(1.5) == (2, 149)
    assert w.rate(1.5) == pytest.approx(0.151)
    assert w.rate(2.9) == pytest.approx(0.151)
    assert w.rate(3.2) == pytest.approx(0.150)  # the first miss left the window
    assert w.rate(3.5) == 0.0  # recovered: nothing missed in the last 2 s
    w.add(4.0, 3, 0)
    w.clear()
    assert w.rate(4.0) == 0.0


def test_a_miss_window_needs_a_window_and_a_rate() -> None:
    with pytest.raises(ValueError):
        MissWindow(0.0, 500.0)
    with pytest.raises(ValueError):
        MissWindow(2.0, 0.0)
