"""The recorder as a real process on a real router: a 10 s run, exact counts, SIGKILL + recover.

The test process plays the stack: it publishes every topic at the default rates (state, joints
and gait phase at 500 Hz; the MPC-rate state copy, thrust, CRD and MPC at 100 Hz; health at
2 Hz; control topics a few times) and remembers every payload it sent, so the recording can be
compared message by message (the state copy is not recorded).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import msgspec
import pytest
import zenoh
from mcap.reader import make_reader

from shared.bus import Bus
from shared.config.zenoh import ZenohConfig
from shared.launcher import ProcessGroup, wait_until
from shared.mcap_io import TruncatedRecordingError, iter_messages, iter_typed, schema_for
from shared.messages import Health
from shared.topics import (
    ALL_TOPICS,
    CMD_JOINTS,
    CMD_THRUST,
    CONTROL_ESTOP,
    CONTROL_GAIT,
    CONTROL_MODE,
    CRD_PREDICTION,
    GAIT_PHASE,
    HEALTH,
    MPC_DIAGNOSTICS,
    PUSH,
    STATE,
    STATE_MPC,
    Topic,
    topic_for_key,
)
from tests.samples import samples

pytestmark = pytest.mark.integration
ROBOT = "rectest"
CONTROL_HZ = 500
#: Publications per control tick (500 Hz): 1 = every tick, 5 = 100 Hz, 250 = 2 Hz.
EVERY: dict[Topic[Any], int] = {
    STATE: 1,
    STATE_MPC: 5,  # a copy of STATE on the MPC's ticks: received, not recorded
    CMD_JOINTS: 1,
    GAIT_PHASE: 1,
    CMD_THRUST: 5,
    CRD_PREDICTION: 5,
    MPC_DIAGNOSTICS: 5,
    HEALTH: 250,
    PUSH: 2000,
    CONTROL_MODE: 1000,
    CONTROL_GAIT: 1000,
    CONTROL_ESTOP: 2500,
}


class FakeStack:
    """Publishes every topic at its default rate from a thread and keeps what it sent."""

    def __init__(self, bus: Bus) -> None:
        self.sent: dict[str, list[bytes]] = {}
        self._pubs: dict[str, Any] = {}
        by_type = {type(m): m for m in samples().values()}
        self._templates = {t: by_type[t.msg_type] for t in ALL_TOPICS}
        for topic in ALL_TOPICS:
            key = topic.key(bus.robot, service="fake")
            cc = zenoh.CongestionControl.BLOCK if topic.reliable else zenoh.CongestionControl.DROP
            self._pubs[key] = bus.session.declare_publisher(key, congestion_control=cc)
        self.ticks = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True)

    def wait_matched(self, timeout_s: float = 20.0) -> None:
        """Until the recorder's subscription has reached every publisher."""
        assert wait_until(
            lambda: all(p.matching_status.matching for p in self._pubs.values()), timeout_s
        ), "the recorder's subscription never matched"

    def _publish(self, topic: Topic[Any], tick: int) -> None:
        msg = self._templates[topic]
        if "tick" in msg.__struct_fields__:
            msg = msgspec.structs.replace(msg, tick=tick)
        payload = msgspec.json.encode(msg)
        key = topic.key(ROBOT, service="fake")
        self._pubs[key].put(payload)
        self.sent.setdefault(key, []).append(payload)

    def _loop(self) -> None:
        t0 = time.perf_counter()
        while not self._stop.is_set():
            tick = self.ticks
            for topic, every in EVERY.items():
                if tick % every == 0:
                    self._publish(topic, tick)
            self.ticks += 1
            left = t0 + self.ticks / CONTROL_HZ - time.perf_counter()
            if left > 0:
                time.sleep(left)

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(5.0)


@pytest.fixture
def bus(zenoh_cfg: ZenohConfig) -> Iterator[Bus]:
    with Bus.open(zenoh_cfg, ROBOT) as b:
        yield b


def _start_recorder(group: ProcessGroup, endpoint: str, path: Path, *extra: str) -> None:
    args = ["--set", f"zenoh.router_endpoint={endpoint}", "--set", f"robot={ROBOT}"]
    args += ["--set", f"recorder.path={path}", *extra]
    group.start_service("recorder", args)


def _wait_alive(bus: Bus, name: str, timeout_s: float = 30.0) -> None:
    assert wait_until(lambda: name in bus.alive_services(0.5), timeout_s), f"{name} never alive"


def test_ten_second_recording_is_complete_and_exact(
    bus: Bus, router_endpoint: str, tmp_path: Path
) -> None:
    path = tmp_path / "run.mcap"
    group = ProcessGroup(out=None)
    _start_recorder(group, router_endpoint, path)
    try:
        _wait_alive(bus, "recorder")
        stack = FakeStack(bus)
        stack.wait_matched()
        stack.start()
        time.sleep(10.0)
        stack.stop()
        time.sleep(1.0)  # let the last samples cross the router
    finally:
        group.stop()
    assert group.children["recorder"].proc.returncode == 0, list(group.children["recorder"].tail)

    with path.open("rb") as f:  # mcap's own (seeking) reader: the file is complete and indexed
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.statistics is not None
    counts = summary.statistics.channel_message_counts
    channels = {ch.topic: ch for ch in summary.channels.values()}
    copies = stack.sent.pop(STATE_MPC.key(ROBOT))
    assert copies and STATE_MPC.key(ROBOT) not in channels
    for key, payloads in stack.sent.items():
        ch = channels[key]
        topic = topic_for_key(key)
        assert topic is not None
        schema = summary.schemas[ch.schema_id]
        assert (schema.encoding, schema.data) == ("jsonschema", schema_for(topic.msg_type))
        assert counts[ch.id] == len(payloads), key
    assert stack.ticks >= 10 * CONTROL_HZ * 0.95
    recorded: dict[str, list[bytes]] = {}
    for key, _, payload in iter_messages(path):
        recorded.setdefault(key, []).append(payload)
    for key, payloads in stack.sent.items():
        assert recorded[key] == payloads, f"{key}: payloads differ from what was published"
    # the recorder recorded its own Health: nothing dropped, nothing queued at the end
    own = [h for _, h in iter_typed(path, HEALTH) if h.service == "recorder"]
    assert len(own) >= 15
    assert own[-1].drops == {} and own[-1].status == "ok"


def test_sigkill_then_recover_keeps_all_but_the_last_chunk(
    bus: Bus, router_endpoint: str, tmp_path: Path
) -> None:
    path = tmp_path / "killed.mcap"
    group = ProcessGroup(out=None)
    _start_recorder(group, router_endpoint, path, "--set", "recorder.flush_s=0.5")
    health: list[Health] = []
    bus.subscribe(HEALTH, health.append, service="recorder")
    try:
        _wait_alive(bus, "recorder")
        stack = FakeStack(bus)
        stack.wait_matched()
        stack.start()
        assert wait_until(lambda: bool(health) and health[-1].extra["flushed"] > 3000, 30.0)
        flushed_seen = health[-1].extra["flushed"]
        sent_at_kill = len(stack.sent[STATE.key(ROBOT)])
        os.killpg(group.children["recorder"].proc.pid, signal.SIGKILL)
        group.wait("recorder", 10.0)
        stack.stop()
    finally:
        group.stop()

    with pytest.raises(TruncatedRecordingError):
        list(iter_messages(path))
    out = tmp_path / "fixed.mcap"
    cli = [sys.executable, "-m", "thrustwalk.cli.main", "recover", str(path), "--out", str(out)]
    done = subprocess.run(cli, capture_output=True, text=True, timeout=60, check=False)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "truncated" in done.stdout

    with out.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.statistics is not None
    kept = summary.statistics.message_count
    assert kept >= flushed_seen, "recover lost messages that were in complete chunks"
    state_key = STATE.key(ROBOT)
    kept_states = [p for k, _, p in iter_messages(out) if k == state_key]
    sent_states = stack.sent[state_key]
    assert kept_states == sent_states[: len(kept_states)], "not a prefix of what was published"
    # what is lost is at most the chunk in progress: flush_s (0.5 s) plus the Health period
    lost_s = (sent_at_kill - len(kept_states)) / CONTROL_HZ
    assert lost_s < 0.5 + 0.5 + 0.5, f"lost {lost_s:.2f} s of state"
