"""Stripping contact labels (thrustwalk.experiments.strip): labels gone, everything else kept."""

from __future__ import annotations

import json
from pathlib import Path

import msgspec
import pytest

from shared.mcap_io import McapFileWriter
from shared.mcap_read import iter_messages
from shared.messages import JointCommand, RobotState
from shared.topics import CMD_JOINTS, STATE
from thrustwalk.benchmarks.sample import sample_state
from thrustwalk.experiments.strip import has_labels, strip_directory


def record(path: Path) -> None:
    w = McapFileWriter(path)
    for k in range(3):
        w.write(STATE.key("husky"), 1000 + k, msgspec.json.encode(sample_state(k)))
        cmd = JointCommand(tick=k, joint_pos_rad=(0.0, 0.7, -1.4) * 4)
        w.write(CMD_JOINTS.key("husky"), 1001 + k, msgspec.json.encode(cmd))
    w.close()


def test_strip_removes_only_the_contact_labels(tmp_path: Path) -> None:
    src, dst = tmp_path / "src", tmp_path / "dst"
    src.mkdir()
    record(src / "episode_0000.mcap")
    (src / "episode_0000.json").write_text(json.dumps({"gait": "cat"}))
    (src / "manifest.json").write_text("{}")

    result = strip_directory(src, dst)
    assert (result.episodes, result.states) == (1, 3)
    assert has_labels(src / "episode_0000.mcap") and not has_labels(dst / "episode_0000.mcap")
    assert json.loads((dst / "episode_0000.json").read_text()) == {"gait": "cat"}
    assert (dst / "manifest.json").is_file()

    before = list(iter_messages(src / "episode_0000.mcap"))
    after = list(iter_messages(dst / "episode_0000.mcap"))
    assert [(k, t) for k, t, _ in before] == [(k, t) for k, t, _ in after]
    for (key, _, a), (_, _, b) in zip(before, after, strict=True):
        if key != STATE.key("husky"):
            assert a == b  # other topics byte for byte
            continue
        sa, sb = (msgspec.json.decode(x, type=RobotState) for x in (a, b))
        assert sb.foot_contact is None and sb.foot_force_world_n is None
        assert msgspec.structs.replace(sa, foot_contact=None, foot_force_world_n=None) == sb


def test_an_empty_directory_is_an_error(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="no"):
        strip_directory(tmp_path, tmp_path / "out")
