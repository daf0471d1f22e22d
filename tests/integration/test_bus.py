"""The Bus between real processes over a real router on loopback."""

from __future__ import annotations

import json
import queue
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator

import msgspec
import pytest

from shared.bus import Bus
from shared.config.zenoh import ZenohConfig
from shared.launcher import wait_until
from shared.messages import EStop, JointCommand, ResetRequest
from shared.topics import ALL_TOPICS, CMD_JOINTS, RESET, STATE, estop_topic
from tests.samples import samples

pytestmark = pytest.mark.integration
ROBOT = "bustest"


class Peer:
    """The peer process and a queue of its stdout lines."""

    def __init__(self, endpoint: str) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "tests.integration.peer", endpoint, ROBOT],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
        )
        self.lines: queue.Queue[str] = queue.Queue()
        threading.Thread(target=self._pump, daemon=True).start()
        self.expect("READY", 30.0)

    def _pump(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.put(line.rstrip("\n"))

    def expect(self, prefix: str, timeout_s: float = 30.0) -> str:
        """The next line starting with ``prefix`` (others are skipped)."""
        deadline = time.monotonic() + timeout_s
        while (left := deadline - time.monotonic()) > 0:
            try:
                line = self.lines.get(timeout=left)
            except queue.Empty:
                break
            if line.startswith(prefix):
                return line
        raise AssertionError(f"peer printed no {prefix!r} line within {timeout_s} s")

    def close(self) -> None:
        if self.proc.poll() is None:
            assert self.proc.stdin is not None
            self.proc.stdin.close()
            self.proc.wait(10)


@pytest.fixture
def peer(router_endpoint: str) -> Iterator[Peer]:
    p = Peer(router_endpoint)
    yield p
    p.close()


@pytest.fixture
def bus(zenoh_cfg: ZenohConfig) -> Iterator[Bus]:
    with Bus.open(zenoh_cfg, ROBOT) as b:
        yield b


def _wait_route(bus: Bus, peer: Peer) -> None:
    """Publish joints until the peer sees one (subscriptions propagate asynchronously)."""
    pub = bus.publisher(CMD_JOINTS)
    msg = samples()[JointCommand]
    assert isinstance(msg, JointCommand)
    for _ in range(300):  # 30 s: generous for a loaded machine
        pub.put(msg)
        try:
            peer.expect("RECV cmd/joints", 0.1)
            return
        except AssertionError:
            continue
    raise AssertionError("no route to the peer")


def test_every_message_type_crosses_processes(bus: Bus, peer: Peer) -> None:
    assert not bus.wait_alive({"peer"}, 30.0)
    _wait_route(bus, peer)
    by_type = samples()
    for topic in ALL_TOPICS:
        msg = by_type[topic.msg_type]
        bus.publisher(topic, service="x").put(msg)
        line = peer.expect(f"RECV {topic.name} ")
        got = msgspec.json.decode(line.split(" ", 2)[2], type=topic.msg_type)
        assert got == msg


def test_malformed_and_nan_payloads_are_dropped_and_counted(bus: Bus, peer: Peer) -> None:
    _wait_route(bus, peer)
    key = STATE.key(ROBOT)
    good = msgspec.json.encode(samples()[STATE.msg_type])
    bus.put_raw(key, b"{not json")
    bus.put_raw(key, good.replace(b'"t_s":0.014', b'"t_s":1e999'))  # Inf
    bus.put_raw(key, good.replace(b'"t_s":0.014', b'"t_s":null'))  # NaN encodes as null
    bus.put_raw(CMD_JOINTS.key(ROBOT), b'{"tick": 1, "joint_pos_rad": [0.0]}')
    bus.put_raw(key, good)  # the subscriber is still alive afterwards
    peer.expect("RECV state ")
    deadline = time.monotonic() + 5.0
    drops: dict[str, int] = {}
    while time.monotonic() < deadline and sum(drops.values()) < 4:
        drops = json.loads(peer.expect("DROPS ", 5.0).split(" ", 1)[1])
    assert drops.get("state:decode") == 1
    assert drops.get("state:nonfinite") == 2
    assert drops.get("cmd/joints:length") == 1
    assert peer.proc.poll() is None


def test_query_is_answered(bus: Bus, peer: Peer) -> None:
    assert not bus.wait_alive({"peer"}, 30.0)
    reply = bus.request(RESET, ResetRequest(seed=3), timeout_s=5.0)
    assert reply.ok and reply.tick == 45


def test_sigkilled_process_is_seen_gone_through_liveliness(bus: Bus, peer: Peer) -> None:
    alive: dict[str, bool] = {}
    bus.watch_alive(alive.__setitem__)
    assert wait_until(lambda: alive.get("peer") is True, 10.0)
    peer.proc.send_signal(signal.SIGKILL)
    peer.proc.wait(5)
    assert wait_until(lambda: alive.get("peer") is False, 10.0)
    assert "peer" not in bus.alive_services(0.5)


def test_an_estop_on_the_other_ones_key_is_dropped_and_counted(bus: Bus) -> None:
    got: list[EStop] = []
    bus.subscribe_estop(got.append)
    pubs = {e: bus.publisher(estop_topic(e)) for e in (True, False)}
    time.sleep(0.5)  # declarations propagate
    for engaged in (True, False):
        pubs[engaged].put(EStop(engaged=engaged, reason="right key"))
        pubs[not engaged].put(EStop(engaged=engaged, reason="wrong key"))
    assert wait_until(lambda: len(got) >= 2 and bus.drops.total() >= 2, 10.0)
    time.sleep(0.2)
    assert sorted(m.engaged for m in got) == [False, True]
    assert all(m.reason == "right key" for m in got)
    drops = bus.drops.snapshot()
    assert drops == {"control/estop:wrong_key": 1, "control/estop/release:wrong_key": 1}
