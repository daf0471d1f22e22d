"""shared.mcap_io, mcap_rotation, mcap_read: schemas per channel, exact counts, rotation,
truncation and recovery."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import msgspec
import pytest
import zstandard
from mcap.reader import make_reader
from mcap.records import Chunk
from mcap.stream_reader import StreamReader

from services.recorder.service import recording_path
from shared.config import StackConfig
from shared.config.recorder import RecorderConfig
from shared.mcap_io import FILE_METADATA, McapFileWriter, schema_for
from shared.mcap_read import (
    TruncatedRecordingError,
    is_complete,
    iter_messages,
    iter_typed,
    recover,
)
from shared.mcap_rotation import RotatingWriter, retention_victims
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


def _official(path: Path) -> tuple[Any, list[tuple[str, int]], dict[str, dict[str, str]]]:
    """mcap's own seeking reader: summary, (key, sequence) of every message, metadata."""
    with path.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        seqs = [(ch.topic, m.sequence) for _, ch, m in reader.iter_messages(log_time_order=False)]
        meta = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    return summary, seqs, meta


def test_rotation_continues_sequences_and_names_the_previous_file(tmp_path: Path) -> None:
    stream = _sample_stream(500)
    clock = FakeClock()
    meta = {"thrustwalk": {"robot": ROBOT}}
    w = RotatingWriter(
        lambda i: tmp_path / f"s_{i}.mcap", rotate_s=1.0, flush_s=0.3, metadata=meta, clock=clock
    )
    for k, (key, t, payload) in enumerate(stream):
        clock.now = k * 5.0 / len(stream)  # 5 s -> 5 files
        w.write(key, t, payload)
    w.close()
    assert len(w.paths) == 5
    next_seq: dict[str, int] = {}
    total: dict[str, int] = {}
    for i, path in enumerate(w.paths):
        summary, seqs, file_meta = _official(path)
        assert summary is not None and summary.statistics is not None
        assert summary.statistics.message_count == len(seqs) > 0
        assert file_meta["thrustwalk"] == {"robot": ROBOT}
        previous = w.paths[i - 1].name if i else ""
        assert file_meta[FILE_METADATA] == {"index": str(i), "previous": previous}
        for key, seq in seqs:
            assert seq == next_seq.get(key, 0), f"{path.name}: {key} sequence {seq}"
            next_seq[key] = seq + 1
            total[key] = total.get(key, 0) + 1
    expected: dict[str, int] = {}
    for key, _, _ in stream:
        expected[key] = expected.get(key, 0) + 1
    assert total == expected
    assert [m for p in w.paths for m in iter_messages(p)] == stream


def test_retention_victims_oldest_first_never_the_current_file() -> None:
    kept = [(Path("a"), 100), (Path("b"), 100), (Path("c"), 100)]
    assert retention_victims(kept, 50, 0) == 0  # no limit
    assert retention_victims(kept, 50, 350) == 0
    assert retention_victims(kept, 51, 350) == 1
    assert retention_victims(kept, 50, 150) == 2
    assert retention_victims(kept, 1000, 10) == 3  # the current file alone is over: kept
    assert retention_victims([], 1000, 10) == 0


def test_retention_deletes_the_oldest_complete_files(tmp_path: Path) -> None:
    old = []
    for i in range(3):
        p = tmp_path / f"old_{i}.mcap"
        _write(p, _sample_stream(200))
        old.append(p)
    size = old[0].stat().st_size
    limit = int(3.5 * size)
    clock = FakeClock()
    w = RotatingWriter(
        lambda i: tmp_path / f"new_{i}.mcap",
        rotate_s=1.0,
        flush_s=0.1,
        max_total_bytes=limit,
        retained=old,
        clock=clock,
    )
    stream = _sample_stream(2000)
    for k, (key, t, payload) in enumerate(stream):
        clock.now = k * 6.0 / len(stream)
        w.write(key, t, payload)
        being_written = w.current_path
        assert being_written is None or being_written.exists(), "never the file being written"
        complete = [p for p in [*old, *w.paths] if p.exists() and p != being_written]
        assert w.kept_bytes <= limit or not complete, "over the limit with files to delete"
    w.close()
    survivors = [p for p in [*old, *w.paths] if p.exists()]
    gone = [p for p in [*old, *w.paths] if not p.exists()]
    order = [*old, *w.paths]
    assert gone == order[: len(gone)], "the oldest go first"
    assert survivors == order[len(gone) :]
    assert w.deleted_files == len(gone) >= 4
    assert w.deleted_bytes >= 3 * size
    assert sum(p.stat().st_size for p in survivors[:-1]) <= limit


def test_recover_keeps_metadata_sequences_and_chunks(tmp_path: Path) -> None:
    stream = _sample_stream(3000)
    meta = {"thrustwalk": {"robot": ROBOT}, "stack_config": {"json": '{"robot":"husky"}'}}
    clock = FakeClock()
    w = RotatingWriter(
        lambda i: tmp_path / f"m_{i}.mcap",
        chunk_size_bytes=32_768,
        rotate_s=1.0,
        flush_s=0.0,
        metadata=meta,
        clock=clock,
    )
    for k, (key, t, payload) in enumerate(stream):
        clock.now = k * 1.5 / len(stream)  # two files; the second is cut below
        w.write(key, t, payload)
    w.close()
    second = w.paths[1]
    _, want_seqs, want_meta = _official(second)
    cut = tmp_path / "cut.mcap"
    data = second.read_bytes()
    cut.write_bytes(data[: int(len(data) * 0.7)])
    fixed = tmp_path / "fixed.mcap"
    result = recover(cut, fixed, chunk_size_bytes=16_384)
    assert result.truncated and result.metadata == ("thrustwalk", "stack_config", FILE_METADATA)
    summary, seqs, got_meta = _official(fixed)
    assert got_meta == want_meta == {**meta, FILE_METADATA: {"index": "1", "previous": "m_0.mcap"}}
    assert seqs == want_seqs[: len(seqs)] and len(seqs) > 0.3 * len(want_seqs)
    assert seqs[0][1] > 0, "sequence numbers are the recording's, not restarted"
    assert summary is not None and len(summary.chunk_indexes) > 1
    assert {c.compression for c in summary.chunk_indexes} == {"zstd"}
    # a complete file comes out the same: every message, every metadata record
    again = tmp_path / "again.mcap"
    full = recover(second, again)
    assert not full.truncated
    assert _official(again)[1:] == (want_seqs, want_meta)


@pytest.mark.parametrize("level", [1, 3, 9])
def test_zstd_level_is_the_configured_one(tmp_path: Path, level: int) -> None:
    stream = _sample_stream(400)
    path = tmp_path / f"z{level}.mcap"
    w = McapFileWriter(path, zstd_level=level)
    for item in stream:
        w.write(*item)
    w.close()
    assert list(iter_messages(path)) == stream
    with path.open("rb") as f:
        chunks = [r for r in StreamReader(f, emit_chunks=True).records if isinstance(r, Chunk)]
    assert len(chunks) == 1 and chunks[0].compression == "zstd"
    raw = zstandard.ZstdDecompressor().decompress(chunks[0].data)
    assert zstandard.ZstdCompressor(level=level).compress(raw) == chunks[0].data
