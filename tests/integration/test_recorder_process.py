"""The recorder as a real process on a real router: a 10 s run, exact counts, rotation across
files with nothing lost or repeated, retention, SIGKILL + recover (metadata kept).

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
from mcap.records import Message, Metadata
from mcap.stream_reader import StreamReader

from shared.bus import Bus
from shared.config.zenoh import ZenohConfig
from shared.launcher import ProcessGroup, wait_until
from shared.mcap_io import FILE_METADATA, schema_for
from shared.mcap_read import TruncatedRecordingError, is_complete, iter_messages, iter_typed
from shared.messages import Health, RobotState
from shared.topics import (
    ALL_TOPICS,
    CMD_JOINTS,
    CMD_THRUST,
    CONTROL_ESTOP,
    CONTROL_ESTOP_RELEASE,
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
    CONTROL_ESTOP_RELEASE: 2500,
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
    meta: dict[str, dict[str, str]] = {}
    with path.open("rb") as f:  # the metadata records lead the file: whole even when cut
        for record in StreamReader(f).records:
            if isinstance(record, Message):
                break
            if isinstance(record, Metadata):
                meta[record.name] = dict(record.metadata)
    assert set(meta) == {"thrustwalk", "stack_config", FILE_METADATA}
    out = tmp_path / "fixed.mcap"
    cli = [sys.executable, "-m", "thrustwalk.cli.main", "recover", str(path), "--out", str(out)]
    done = subprocess.run(cli, capture_output=True, text=True, timeout=60, check=False)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "truncated" in done.stdout

    with out.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert {m.name: m.metadata for m in reader.iter_metadata()} == meta, "metadata kept"
    assert summary is not None and summary.statistics is not None
    assert len(summary.chunk_indexes) > 1, "the output is chunked"
    kept = summary.statistics.message_count
    assert kept >= flushed_seen, "recover lost messages that were in complete chunks"
    state_key = STATE.key(ROBOT)
    kept_states = [p for k, _, p in iter_messages(out) if k == state_key]
    sent_states = stack.sent[state_key]
    assert kept_states == sent_states[: len(kept_states)], "not a prefix of what was published"
    # what is lost is at most the chunk in progress: flush_s (0.5 s) plus the Health period
    lost_s = (sent_at_kill - len(kept_states)) / CONTROL_HZ
    assert lost_s < 0.5 + 0.5 + 0.5, f"lost {lost_s:.2f} s of state"


def _official(path: Path) -> tuple[Any, list[tuple[str, int, bytes]], dict[str, dict[str, str]]]:
    """mcap's own seeking reader on a complete file: summary, messages, metadata."""
    with path.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        messages = [
            (ch.topic, m.sequence, m.data)
            for _, ch, m in reader.iter_messages(log_time_order=False)
        ]
        meta = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    return summary, messages, meta


def test_rotation_loses_and_repeats_nothing_across_files(
    bus: Bus, router_endpoint: str, tmp_path: Path
) -> None:
    path = tmp_path / "rot.mcap"
    group = ProcessGroup(out=None)
    _start_recorder(group, router_endpoint, path, "--set", "recorder.rotate_s=1.0")
    try:
        _wait_alive(bus, "recorder")
        stack = FakeStack(bus)
        stack.wait_matched()
        stack.start()
        time.sleep(5.0)
        stack.stop()
        time.sleep(1.0)
    finally:
        group.stop()
    assert group.children["recorder"].proc.returncode == 0, list(group.children["recorder"].tail)
    files = sorted(tmp_path.glob("rot*.mcap"), key=lambda p: int("0" + p.stem[4:]))
    assert files[0] == path and len(files) >= 5, files
    recorded: dict[str, list[bytes]] = {}
    next_seq: dict[str, int] = {}
    for i, f in enumerate(files):
        assert is_complete(f), f
        summary, messages, meta = _official(f)
        assert summary is not None and summary.statistics is not None
        assert summary.statistics.message_count == len(messages) > 0
        assert meta[FILE_METADATA] == {"index": str(i), "previous": files[i - 1].name if i else ""}
        assert "stack_config" in meta and "thrustwalk" in meta
        for key, seq, payload in messages:
            assert seq == next_seq.get(key, 0), f"{f.name}: {key} sequence {seq}"
            next_seq[key] = seq + 1
            recorded.setdefault(key, []).append(payload)
    stack.sent.pop(STATE_MPC.key(ROBOT))
    for key, payloads in stack.sent.items():
        assert recorded[key] == payloads, f"{key}: {len(recorded[key])} of {len(payloads)}"
    decode = msgspec.json.Decoder(RobotState).decode
    ticks = [decode(p).tick for p in recorded[STATE.key(ROBOT)]]
    assert ticks == list(range(len(ticks))), "the states' ticks run on across the files"
    assert len(ticks) == stack.ticks


def test_retention_deletes_oldest_first_and_counts_in_health(
    bus: Bus, router_endpoint: str, tmp_path: Path
) -> None:
    old = tmp_path / f"{ROBOT}_20000101_000000.mcap"  # an earlier recording of the scheme
    group0 = ProcessGroup(out=None)  # a short first recording makes it
    _start_recorder(group0, router_endpoint, old)
    try:
        _wait_alive(bus, "recorder")
        time.sleep(1.5)
    finally:
        group0.stop()
    assert is_complete(old)
    os.utime(old, (time.time() - 3600, time.time() - 3600))
    other = tmp_path / "notes.mcap"  # not of the scheme: never touched
    other.write_bytes(old.read_bytes())

    health: list[Health] = []
    bus.subscribe(HEALTH, health.append, service="recorder")
    group = ProcessGroup(out=None)
    args = ["--set", f"zenoh.router_endpoint={router_endpoint}", "--set", f"robot={ROBOT}"]
    args += ["--set", f"recorder.out_dir={tmp_path}", "--set", "recorder.rotate_s=0.5"]
    args += ["--set", "recorder.max_total_bytes=1"]  # every complete file goes
    group.start_service("recorder", args)
    try:
        _wait_alive(bus, "recorder")
        stack = FakeStack(bus)
        stack.wait_matched()
        stack.start()
        assert wait_until(lambda: bool(health) and health[-1].extra["deleted_files"] >= 4, 30.0)
        stack.stop()
        time.sleep(1.0)
        last = health[-1]
    finally:
        group.stop()
    assert group.children["recorder"].proc.returncode == 0
    assert not old.exists(), "the oldest complete recording goes first"
    assert other.exists()
    # at most the file written last is left (none if a rotation closed it just before the stop)
    left = sorted(p for p in tmp_path.glob(f"{ROBOT}_*.mcap"))
    assert len(left) <= 1 and all(is_complete(p) for p in left), left
    assert last.extra["files"] + 1 >= last.extra["deleted_files"] >= 4  # + the old one
    assert last.extra["deleted_bytes"] > 0
    assert last.extra["kept_bytes"] < 1_000_000  # the file being written, alone
