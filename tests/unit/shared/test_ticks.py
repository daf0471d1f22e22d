"""The lockstep schedule and barrier."""

from __future__ import annotations

import threading

from shared.config.stack import RatesConfig
from shared.ticks import Due, TickBarrier, schedule


def test_schedule_follows_the_services() -> None:
    rates = RatesConfig(physics_hz=1000, control_hz=500, mpc_hz=100)
    due = schedule(rates, ("gait", "mpc", "recorder"))
    assert due == (Due("cmd/joints", "gait", 1), Due("cmd/thrust", "mpc", 5))
    assert schedule(rates, ()) == ()
    assert [d.topic for d in due if d.due_at(3)] == ["cmd/joints"]
    assert [d.topic for d in due if d.due_at(10)] == ["cmd/joints", "cmd/thrust"]


def test_barrier_waits_for_what_is_due_and_names_the_missing() -> None:
    rates = RatesConfig()
    barrier = TickBarrier(schedule(rates, ("gait", "mpc")))
    assert [d.service for d in barrier.wait(0, timeout_s=0.01)] == ["gait", "mpc"]
    threading.Timer(0.05, barrier.arrived, ("cmd/joints", 0)).start()
    barrier.arrived("cmd/thrust", 0)
    assert barrier.wait(0, timeout_s=5.0) == []
    barrier.arrived("cmd/joints", 1)
    assert barrier.wait(1, timeout_s=0.01) == []  # thrust not due at tick 1
    barrier.arrived("cmd/joints", 0)  # a stale reply does not move the barrier back
    assert barrier.missing(1) == []
    barrier.reset()
    assert [d.service for d in barrier.missing(0)] == ["gait", "mpc"]
