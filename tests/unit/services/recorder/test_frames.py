"""The recorder's Foxglove channel: a FrameTransforms message after every state, in every file."""

from __future__ import annotations

import itertools
from pathlib import Path

import msgspec
from mcap.reader import make_reader

from services.recorder.frames import FrameTransformWriter, robot_urdf
from shared.config import load_stack
from shared.foxglove import SCHEMA_ENCODING, SCHEMA_NAME, FrameTransforms, schema_data, tf_key
from shared.mcap_read import iter_messages
from shared.messages import CrdPrediction, RobotState
from shared.topics import CRD_PREDICTION, STATE
from tests.samples import samples

ROBOT = "husky"
T0 = 1_798_000_000_000_000_000


def _stream(n: int) -> list[tuple[str, int, bytes]]:
    """``n`` states, each followed by a CRD prediction, 2 ms apart."""
    state, crd = samples()[RobotState], samples()[CrdPrediction]
    out = []
    for i in range(n):
        t = T0 + i * 2_000_000
        s = msgspec.structs.replace(state, tick=i, t_s=i * 0.002)
        out.append((STATE.key(ROBOT), t, msgspec.json.encode(s)))
        c = msgspec.structs.replace(crd, tick=i)
        out.append((CRD_PREDICTION.key(ROBOT), t + 1, msgspec.json.encode(c)))
    return out


def _writer(path: Path, **kwargs: int) -> FrameTransformWriter:
    paths = [path, *(path.with_name(f"{path.stem}_{i}.mcap") for i in range(1, 50))]
    return FrameTransformWriter(paths.__getitem__, urdf_path=robot_urdf(load_stack([])), **kwargs)


def test_every_state_gets_its_frames_with_foxgloves_schema(tmp_path: Path) -> None:
    path = tmp_path / "rec.mcap"
    writer = _writer(path)
    stream = _stream(200)
    for item in stream:
        writer.write(*item)
    writer.close()
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.statistics is not None
    channels = {c.topic: c for c in summary.channels.values()}
    tf = channels[tf_key(ROBOT)]
    schema = summary.schemas[tf.schema_id]
    assert (schema.name, schema.encoding, schema.data) == (
        SCHEMA_NAME,
        SCHEMA_ENCODING,
        schema_data(),
    )
    assert tf.message_encoding == "json"
    assert summary.statistics.channel_message_counts[tf.id] == 200
    frames = FrameTransforms(robot_urdf(load_stack([])))
    decode = msgspec.json.Decoder(RobotState).decode
    recorded = list(iter_messages(path))
    # the input, verbatim and in order, with each state's frames right after it
    assert [r for r in recorded if r[0] != tf_key(ROBOT)] == stream
    for (key, t, payload), (tf_k, tf_t, tf_payload) in itertools.pairwise(recorded):
        if key == STATE.key(ROBOT):
            assert (tf_k, tf_t) == (tf_key(ROBOT), t)
            assert tf_payload == frames.encode(decode(payload), t)
    assert (writer.tf_written, writer.tf_skipped, writer.tf_ignored) == (200, 0, 0)


def test_every_rotated_file_registers_the_channel(tmp_path: Path) -> None:
    writer = _writer(tmp_path / "rot.mcap", rotate_bytes=20_000, chunk_size_bytes=4096)
    for item in _stream(300):
        writer.write(*item)
    writer.close()
    assert len(writer.paths) > 2
    total = 0
    for path in writer.paths:
        with path.open("rb") as f:
            summary = make_reader(f).get_summary()
        assert summary is not None and summary.statistics is not None
        tf = [c for c in summary.channels.values() if c.topic == tf_key(ROBOT)]
        assert len(tf) == 1, path
        assert summary.schemas[tf[0].schema_id].name == SCHEMA_NAME
        total += summary.statistics.channel_message_counts[tf[0].id]
    assert total == 300


def test_a_bad_state_is_kept_without_frames_and_bus_frames_are_not_doubled(
    tmp_path: Path,
) -> None:
    path = tmp_path / "bad.mcap"
    writer = _writer(path)
    bad = b'{"tick": 1}'
    writer.write(STATE.key(ROBOT), T0, bad)
    writer.write(tf_key(ROBOT), T0 + 1, b'{"transforms": []}')  # e.g. a replayed recording's
    writer.write(*_stream(1)[0])
    writer.close()
    keys = [(k, p) for k, _, p in iter_messages(path)]
    assert keys[0] == (STATE.key(ROBOT), bad)
    assert [k for k, _ in keys] == [STATE.key(ROBOT), STATE.key(ROBOT), tf_key(ROBOT)]
    assert (writer.tf_written, writer.tf_skipped, writer.tf_ignored) == (1, 1, 1)


def test_tf_hz_thins_the_frames_not_the_states(tmp_path: Path) -> None:
    path = tmp_path / "thin.mcap"
    writer = FrameTransformWriter(
        [path, *(path.with_name(f"thin_{i}.mcap") for i in range(1, 50))].__getitem__,
        urdf_path=robot_urdf(load_stack([])),
        tf_hz=50.0,
        rotate_bytes=60_000,
        chunk_size_bytes=4096,
    )
    stream = _stream(1000)  # 2 s of states, 2 ms apart
    for item in stream:
        writer.write(*item)
    writer.close()
    assert len(writer.paths) > 2
    recorded = [m for p in writer.paths for m in iter_messages(p)]
    assert [r for r in recorded if r[0] != tf_key(ROBOT)] == stream, "every state is kept"
    tf_times = [t for k, t, _ in recorded if k == tf_key(ROBOT)]
    # every 10th state (20 ms), plus the first state of each rotated file
    state = STATE.key(ROBOT)
    firsts = [next(t for k, t, _ in iter_messages(p) if k == state) for p in writer.paths]
    assert set(firsts) <= set(tf_times)
    gaps = [b - a for a, b in itertools.pairwise(tf_times)]
    assert all(g >= 20_000_000 for g, t in zip(gaps, tf_times[1:], strict=True) if t not in firsts)
    assert sum(g == 20_000_000 for g in gaps) >= 0.9 * len(gaps)
    assert len(writer.paths) + 99 >= len(tf_times) >= 100
    assert writer.tf_written == len(tf_times)
    assert writer.tf_written + writer.tf_thinned == 1000
    for path in writer.paths:  # in each file, the first state has its frames
        keys = [k for k, _, _ in iter_messages(path)]
        first = keys.index(STATE.key(ROBOT))
        assert keys[first + 1] == tf_key(ROBOT), path
