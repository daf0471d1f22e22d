"""The bus's drop counter: every drop counted, its log lines rate-limited per key."""

from __future__ import annotations

import logging
import time

import pytest

from shared.bus import LOG_EVERY_S, DropCounter


def test_a_flood_of_drops_logs_a_line_per_key_per_period(
    caplog: pytest.LogCaptureFixture, monkeypatch: pytest.MonkeyPatch
) -> None:
    now = [1000.0]
    monkeypatch.setattr(time, "monotonic", lambda: now[0])  # the clock shared.bus reads
    drops = DropCounter()
    with caplog.at_level(logging.WARNING, logger="shared.bus"):
        for _ in range(20_000):
            drops.count("disturbance/push", "refused", "x" * 10_000)
        drops.count("cmd/joints", "decode")
        assert len(caplog.records) == 2  # the first of each key
        now[0] += LOG_EVERY_S
        for _ in range(5):
            drops.count("disturbance/push", "refused")
    assert drops.snapshot() == {"disturbance/push:refused": 20_005, "cmd/joints:decode": 1}
    assert len(caplog.records) == 3
    assert "dropped 20000 more refused on disturbance/push" in caplog.records[-1].getMessage()
    assert all(len(r.getMessage()) < 400 for r in caplog.records)  # details are cut
