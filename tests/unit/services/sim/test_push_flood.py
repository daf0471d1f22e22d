"""A flood of pushes: refused beyond the bounds (``sim.push``), counted in Health, no crash,
and the plant's schedule stays short. (Its step cost under the flood: ``thrustwalk bench --only
push_flood``; no timing here.)"""

from __future__ import annotations

import msgspec
import numpy as np

from services.sim.pushes import PushSchedule
from services.sim.service import SimService
from shared.config import load_stack
from shared.config.sim import PushLimits
from shared.messages import Push, PushAck
from shared.runtime import HealthReporter
from shared.topics import PUSH, PUSH_REQUEST
from tests.fuzz.harness import build

FLOOD = 20_000


def test_schedule_bounds_pending_and_rate() -> None:
    lim = PushLimits(max_pending=3, max_per_s=5)
    sched = PushSchedule(lim, physics_hz=1000)
    far = [Push(force_world_n=(1.0, 0.0, 0.0), duration_s=0.01, start_s=1.0 + i) for i in range(5)]
    acks = [sched.request(p, 0) for p in far]
    assert [a.accepted for a in acks] == [True, True, True, False, False]
    assert "3 pushes pending, the limit is 3" in acks[3].reason
    assert sched.refused == 2
    sched.clear()
    steps = range(0, 1000, 20)  # one every 20 ms for 1 s, each over before the next
    acks = [sched.request(Push(force_world_n=(1.0, 0, 0), duration_s=0.001), k) for k in steps]
    assert sum(a.accepted for a in acks) == 5  # max_per_s in the second
    assert "accepted in the last second" in next(a.reason for a in acks if not a.accepted)
    ack = sched.request(Push(force_world_n=(1.0, 0, 0), duration_s=0.001), 1001)
    assert ack.accepted  # the window has moved on


def test_the_flood_bounds_clear_at_the_step_they_say() -> None:
    """Before ``flood_clear_step`` every push is refused by the bounds; at it, one is not."""
    lim = PushLimits(max_pending=3, max_per_s=5)
    rng = np.random.default_rng(1)
    for _ in range(200):
        sched = PushSchedule(lim, physics_hz=100)
        now = 0
        for _ in range(int(rng.integers(1, 12))):
            now += int(rng.integers(0, 40))
            lead = float(rng.uniform(0.0, 2.0))
            dur = float(rng.uniform(0.01, 1.0))
            sched.request(
                Push(force_world_n=(1.0, 0, 0), duration_s=dur, start_s=now / 100 + lead), now
            )
        clear = sched.flood_clear_step(now)
        for step in range(now, clear):
            assert sched._flood(step), (now, clear, step)
        assert not sched._flood(clear)


def test_20000_pushes_are_refused_beyond_the_bound_and_counted() -> None:
    cfg = load_stack(["sim.settle_s=0", "lockstep.enabled=false"])
    sim, session, ctx = build("sim", cfg, SimService)
    assert isinstance(sim, SimService)
    lim = cfg.sim.push
    key = PUSH.key(cfg.robot)
    qkey = PUSH_REQUEST.key(cfg.robot)
    encode = msgspec.json.encode
    rng = np.random.default_rng(0)
    accepted = 0
    admitted: set[str] = set()  # ids of the pushes the plant scheduled, seen while pending
    try:
        for i in range(FLOOD):
            force = tuple(rng.uniform(-80.0, 80.0, 3).tolist())
            lead = float(rng.uniform(0.0, 70.0))
            push = Push(force_world_n=force, duration_s=0.01, start_s=lead, push_id=f"f{i}")
            if i % 10:
                assert session.deliver(key, encode(push)) == 1
            else:  # every tenth with an answer
                (q,) = session.query(qkey, encode(push))
                ack = msgspec.json.decode(q.replies[0], type=PushAck)
                accepted += ack.accepted
            if i % 100 == 0:
                with ctx.lock:
                    sim._step()
            pending = sim.plant.pushes.pushes
            assert len(pending) <= lim.max_pending
            admitted.update(p.push_id for p in pending)  # steps come after: none ended unseen
        health = HealthReporter(ctx, sim).snapshot()
    finally:
        sim.close()
    refused = FLOOD - len(admitted)  # every push not scheduled, read or not, is a refusal
    assert 0 < accepted <= len(admitted)
    assert 0 < sim.plant.pushes.refused < refused  # most refused unread, while the bounds hold
    assert sim.pushes_refused == refused
    assert health.drops["disturbance/push:refused"] == refused
    assert health.extra["pushes_refused"] == refused
    assert refused >= FLOOD - lim.max_pending - lim.max_per_s * (FLOOD / 100 * 0.002 + 1) - 1
    assert health.extra["pushes_pending"] <= lim.max_pending
    assert "disturbance/push:handler_error" not in health.drops
    assert health.status == "ok"


def test_scenario_pushes_are_not_flood_bounded() -> None:
    """A scenario's pushes come from the config: only the limits of one push apply."""
    sched = PushSchedule(PushLimits(max_pending=2, max_per_s=1), physics_hz=1000)
    specs = load_stack(
        [
            "scenario.pushes=["
            + ",".join(
                f"{{start_s: {i}.0, duration_s: 0.1, force_n: [0, 5, 0]}}" for i in range(1, 6)
            )
            + "]"
        ]
    ).scenario.pushes
    sched.schedule_scenario(specs)
    assert len(sched.pushes) == 5
    ack = sched.request(Push(force_world_n=(1.0, 0.0, 0.0), duration_s=0.01), 0)
    assert not ack.accepted and "pending" in ack.reason  # the bus's pushes still are


def test_pushes_at_the_float_range_are_refused_not_raised() -> None:
    """Found by the fuzzer: a start or duration near 1e308 overflowed the step conversion."""
    sched = PushSchedule(PushLimits(), physics_hz=500)
    for push in (
        Push(force_world_n=(0.0, 5.0, 0.0), duration_s=1e308),
        Push(force_world_n=(0.0, 5.0, 0.0), duration_s=0.1, start_s=1e308),
        Push(force_world_n=(1e308, 1e308, 0.0), duration_s=0.1),
    ):
        ack = sched.request(push, 0)
        assert not ack.accepted and ("limit" in ack.reason or "ahead" in ack.reason)
    assert sched.pushes == [] and sched.refused == 3
