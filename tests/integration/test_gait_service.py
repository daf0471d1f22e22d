"""The gait service as a real process on a real router: replies per tick, re-sends, requests,
e-stop, bad requests counted in Health.

The test plays the plant: it publishes RobotStates and reads JointCommand and GaitPhase.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterator
from typing import TypeVar

import msgspec
import pytest

from shared.bus import Bus
from shared.config.zenoh import ZenohConfig
from shared.launcher import Child, ProcessGroup, wait_until
from shared.messages import EStop, GaitCommand, GaitPhase, Health, JointCommand, Msg
from shared.topics import CMD_JOINTS, CONTROL_GAIT, GAIT_PHASE, HEALTH, STATE, estop_topic
from thrustwalk.benchmarks.sample import sample_state

pytestmark = pytest.mark.integration
ROBOT = "gaittest"
M = TypeVar("M", bound=Msg)


class Plant:
    """Collects the gait's replies and publishes states."""

    def __init__(self, bus: Bus) -> None:
        self.lock = threading.Lock()
        self.joints: list[JointCommand] = []
        self.phases: list[GaitPhase] = []
        self.health: list[Health] = []
        bus.subscribe(CMD_JOINTS, self._add(self.joints))
        bus.subscribe(GAIT_PHASE, self._add(self.phases))
        bus.subscribe(HEALTH, self._add(self.health), service="gait")
        self.state = bus.publisher(STATE)
        self.gait = bus.publisher(CONTROL_GAIT)
        self.estop = {e: bus.publisher(estop_topic(e)) for e in (True, False)}

    def _add(self, into: list[M]) -> Callable[[M], None]:
        def on(msg: M) -> None:
            with self.lock:
                into.append(msg)

        return on

    def resend_until_answered(self, tick: int) -> bool:
        """Publish state(tick) once; True once it has been answered."""
        self.state.put(sample_state(tick))
        return self.answered(tick)

    def answered(self, tick: int, count: int = 1) -> bool:
        with self.lock:
            return sum(j.tick == tick for j in self.joints) >= count

    def step(self, tick: int, *, estop: bool = False) -> JointCommand:
        """Publish state(tick) and wait for its JointCommand (what a lockstep plant does)."""
        self.state.put(msgspec.structs.replace(sample_state(tick), estop=estop))
        assert wait_until(lambda: self.answered(tick), 10.0), f"no reply to tick {tick}"
        with self.lock:
            return [j for j in self.joints if j.tick == tick][-1]


@pytest.fixture(scope="module")
def plant(router_endpoint: str) -> Iterator[tuple[Plant, Child]]:
    argv = [
        "--set", f"zenoh.router_endpoint={router_endpoint}",
        "--set", f"robot={ROBOT}",
        "--scenario", "trot",
    ]  # fmt: skip
    group = ProcessGroup(out=None)
    with Bus.open(ZenohConfig(router_endpoint=router_endpoint), ROBOT) as bus:
        child = group.start_service("gait", argv)
        try:
            up = wait_until(
                lambda: "gait" in bus.alive_services(0.3) or child.proc.poll() is not None, 60.0
            )
            assert up and child.proc.poll() is None, "\n".join(child.tail)
            p = Plant(bus)
            # discovery: re-send tick 0 until the first reply comes back
            assert wait_until(lambda: p.resend_until_answered(0), 20.0, period_s=0.2)
            yield p, child
        finally:
            group.stop()


def test_every_state_is_answered_with_its_tick(plant: tuple[Plant, Child]) -> None:
    p, _ = plant
    for tick in range(1, 400):  # past the start delay: trotting
        p.step(tick)
    assert wait_until(lambda: any(ph.tick == 399 for ph in p.phases), 5.0)
    with p.lock:
        last = [ph for ph in p.phases if ph.tick == 399][-1]
    assert last.gait == "trot"
    assert last.cmd_vel[0] > 0.0


def test_a_resent_state_gets_the_same_reply(plant: tuple[Plant, Child]) -> None:
    p, _ = plant
    first = p.step(400)
    p.state.put(sample_state(400))
    assert wait_until(lambda: p.answered(400, count=2), 5.0)
    with p.lock:
        replies = [j for j in p.joints if j.tick == 400]
    assert all(r == first for r in replies)


def test_requests_estop_and_bad_gait_names(plant: tuple[Plant, Child]) -> None:
    p, child = plant
    p.gait.put(GaitCommand(gait="pronk"))
    assert wait_until(
        lambda: any(h.drops.get("control/gait:unknown_gait", 0) >= 1 for h in p.health), 10.0
    )
    p.gait.put(GaitCommand(gait="cat", vx_m_s=0.1))
    for tick in range(401, 1000):
        p.step(tick)
        with p.lock:
            if p.phases and p.phases[-1].gait == "cat":
                break
    with p.lock:
        assert p.phases[-1].gait == "cat"
    p.estop[True].put(EStop(engaged=True))
    assert wait_until(lambda: any(h.extra.get("estop") == 1.0 for h in p.health[-3:]), 10.0)
    held = [p.step(t).joint_pos_rad for t in range(1000, 1020)]
    assert all(h == held[0] for h in held)
    p.estop[False].put(EStop(engaged=False))
    assert wait_until(lambda: any(h.extra.get("estop") == 0.0 for h in p.health[-2:]), 10.0)
    resumed = p.step(1020).joint_pos_rad  # standing on the held pose: no jump
    assert max(abs(a - b) for a, b in zip(resumed, held[0], strict=True)) < 0.01
    assert child.proc.poll() is None
