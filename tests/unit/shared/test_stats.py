"""Rolling statistics: handler timings, single and batched."""

from __future__ import annotations

import pytest

from shared.stats import HandlerStats


def test_batches_count_every_message_and_record_their_mean() -> None:
    stats = HandlerStats()
    stats.record(10e-6)
    stats.record_batch(300e-6, 10)
    stats.record_batch(1.0, 0)  # an empty batch is nothing
    handled, p50, _ = stats.summary()
    assert handled == 11
    assert p50 == pytest.approx(20.0)
