"""shared.mcap_io: schemas per channel, exact counts, rotation, truncation and recovery."""

from __future__ import annotations

import json
import time
from pathlib import Path

import msgspec
import pytest
from mcap.reader import make_reader

from services.recorder.service import recording_path
from shared.config import StackConfig
from shared.config.recorder import RecorderConfig
from shared.mcap_io import (
    McapFileWriter,
    RotatingWriter,
    TruncatedRecordingError,
    is_complete,
    iter_messages,
    iter_typed,
    recover,
    schema_for,
)
from shared.messages import Msg, RobotState
from shared.topics import ALL_TOPICS, HEALTH, STATE, topic_for_key
from tests.samples import samples

ROBOT = "husky"


def _sample_stream(n_state: int = 300) -> list[tuple[str, int, bytes]]:
    """A state stream plus one message of every other type, with increasing log times."""
    out: list[tuple[str, int, bytes]] = []
    state = samples()[RobotState]
    t = 1_700_000_000_000_000_000
    for i in range(n_state):
        msg = msgspec.structs.replace(state, tick=i, t_s=i * 0.002)
        out.append((STATE.key(ROBOT), t + i * 2_000_000, msgspec.json.encode(msg)))
    by_type = {type(m): m for m in samples().values()}
    for j, topic in enumerate(ALL_TOPICS):
        key = topic.key(ROBOT, service="sim")
        out.append((key, t + n_state * 2_000_000 + j, msgspec.json.encode(by_type[topic.msg_type])))
    return out


def _write(
    path: Path, stream: list[tuple[str, int, bytes]], chunk_size_bytes: int = 1 << 20
) -> None:
    w = McapFileWriter(path, chunk_size_bytes=chunk_size_bytes)
    for key, t, payload in stream:
        w.write(key, t, payload)
    w.close()


def test_every_channel_has_its_schema_and_exact_counts(tmp_path: Path) -> None:
    stream = _sample_stream()
    path = tmp_path / "a.mcap"
    _write(path, stream)
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.statistics is not None
    expected: dict[str, int] = {}
    for key, _, _ in stream:
        expected[key] = expected.get(key, 0) + 1
    counts = summary.statistics.channel_message_counts
    by_topic = {ch.topic: ch for ch in summary.channels.values()}
    assert set(by_topic) == set(expected)
    for key, ch in by_topic.items():
        assert counts[ch.id] == expected[key]
        assert ch.message_encoding == "json"
        schema = summary.schemas[ch.schema_id]
        topic = topic_for_key(key)
        assert topic is not None
        assert schema.encoding == "jsonschema"
        assert schema.name == f"thrustwalk.{topic.msg_type.__name__}"
        assert schema.data == schema_for(topic.msg_type)
        doc = json.loads(schema.data)
        assert doc["type"] == "object" and doc["title"] == topic.msg_type.__name__
    # payloads verbatim, in write order
    assert list(iter_messages(path)) == stream


def test_unknown_keys_are_kept_without_schema(tmp_path: Path) -> None:
    path = tmp_path / "u.mcap"
    _write(path, [("thrustwalk/husky/not/a/topic", 5, b'{"x":1}')])
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    (channel,) = summary.channels.values()
    assert channel.schema_id == 0
    assert list(iter_messages(path)) == [("thrustwalk/husky/not/a/topic", 5, b'{"x":1}')]


def test_iter_typed_decodes_one_topic_of_one_robot(tmp_path: Path) -> None:
    stream = _sample_stream(50)
    stream.append(("thrustwalk/other/state", stream[-1][1] + 1, stream[0][2]))
    path = tmp_path / "t.mcap"
    _write(path, stream)
    ticks = [m.tick for _, m in iter_typed(path, STATE, robot=ROBOT)]
    assert ticks == [*range(50), 7]  # the stream ends with one sample of every topic
    assert len(list(iter_typed(path, STATE))) == 52
    health = [m for _, m in iter_typed(path, HEALTH)]
    assert len(health) == 1 and health[0].service == "sim"


class FakeClock:
    """A settable monotonic clock."""

    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def test_rotation_by_size_and_time_keeps_every_message(tmp_path: Path) -> None:
    stream = _sample_stream(2000)
    clock = FakeClock()
    w = RotatingWriter(
        lambda i: tmp_path / f"r_{i}.mcap",
        chunk_size_bytes=8192,
        rotate_bytes=5_000,
        flush_s=0.0,
        clock=clock,
    )
    for key, t, payload in stream:
        w.write(key, t, payload)
    w.close()
    assert len(w.paths) > 2
    replayed = [m for p in w.paths for m in iter_messages(p)]
    assert replayed == stream

    clock.now = 0.0
    w2 = RotatingWriter(lambda i: tmp_path / f"t_{i}.mcap", rotate_s=1.0, flush_s=0.0, clock=clock)
    for k, (key, t, payload) in enumerate(stream[:100]):
        clock.now = k * 0.05  # 5 s in total -> 5 files
        w2.write(key, t, payload)
    w2.close()
    assert len(w2.paths) == 5
    assert [m for p in w2.paths for m in iter_messages(p)] == stream[:100]


def test_flush_policy_hands_whole_chunks_to_the_os(tmp_path: Path) -> None:
    clock = FakeClock()
    w = RotatingWriter(lambda i: tmp_path / "f.mcap", flush_s=1.0, clock=clock)
    stream = _sample_stream(100)
    for key, t, payload in stream[:50]:
        w.write(key, t, payload)
    assert w.flushed_messages == 0
    clock.now = 1.5
    w.tick()
    assert w.flushed_messages == 50
    on_disk = list(iter_messages(tmp_path / "f.mcap", allow_truncated=True))
    assert on_disk == stream[:50]
    w.close()
    assert w.flushed_messages == w.messages == 50


def test_truncated_file_raises_then_recovers_to_a_clean_prefix(tmp_path: Path) -> None:
    stream = _sample_stream(3000)
    path = tmp_path / "full.mcap"
    _write(path, stream, chunk_size_bytes=32_768)
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * 0.6)])
    with pytest.raises(TruncatedRecordingError):
        list(iter_messages(cut))
    assert is_complete(path)
    assert not is_complete(cut)
    assert not is_complete(tmp_path / "missing.mcap")
    (tmp_path / "empty.mcap").write_bytes(b"")
    assert not is_complete(tmp_path / "empty.mcap")
    fixed = tmp_path / "fixed.mcap"
    result = recover(cut, fixed)
    assert result.truncated
    kept = list(iter_messages(fixed))
    assert kept == stream[: len(kept)]
    assert result.messages == len(kept) > 0.5 * len(stream)
    assert is_complete(fixed)
    with fixed.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.message_count == len(kept)
    assert all(
        summary.schemas[c.schema_id].encoding == "jsonschema" for c in summary.channels.values()
    )
    with pytest.raises(ValueError, match="must differ"):
        recover(fixed, fixed)


def test_recording_path_from_config() -> None:
    started = time.strptime("2030-01-02 03:04:05", "%Y-%m-%d %H:%M:%S")
    cfg = StackConfig(robot="husky", recorder=RecorderConfig(out_dir="rec"))
    assert recording_path(cfg, 0, started) == Path("rec/husky_20300102_030405.mcap")
    assert recording_path(cfg, 2, started) == Path("rec/husky_20300102_030405_2.mcap")
    explicit = StackConfig(recorder=RecorderConfig(path="/tmp/x/run.mcap"))
    assert recording_path(explicit, 0, started) == Path("/tmp/x/run.mcap")
    assert recording_path(explicit, 1, started) == Path("/tmp/x/run_1.mcap")


@pytest.mark.parametrize("msg", list(samples().values()), ids=lambda m: type(m).__name__)
def test_schema_accepts_the_sample(msg: Msg) -> None:
    doc = json.loads(schema_for(type(msg)))
    payload = msgspec.json.decode(msgspec.json.encode(msg))
    assert set(doc["required"]) <= set(payload)
    assert set(payload) <= set(doc["properties"])
