"""``collect`` writes each returned episode atomically: never half a file, never two copies."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from shared.mcap_io import McapFileWriter
from thrustwalk.cli.collect import Recorded, episode_done, save_episode, write_atomic

PLAN = {"name": "episode_0000", "gait": "trot", "sim_seed": 3}


def _mcap_bytes(tmp: Path) -> bytes:
    path = tmp / "source.mcap"
    McapFileWriter(path).close()
    data = path.read_bytes()
    path.unlink()
    return data


def test_a_write_that_fails_leaves_nothing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    def crash(_src: str, _dst: Path) -> None:
        raise OSError("disk gone")

    monkeypatch.setattr(os, "replace", crash)
    with pytest.raises(OSError, match="disk gone"):
        write_atomic(tmp_path / "episode_0000.mcap", b"x" * 1000)
    assert list(tmp_path.iterdir()) == []


def test_a_rewrite_replaces_the_old_file_whole(tmp_path: Path) -> None:
    path = tmp_path / "a.bin"
    write_atomic(path, b"old" * 100)
    write_atomic(path, b"new")
    assert path.read_bytes() == b"new" and list(tmp_path.iterdir()) == [path]


def test_a_saved_episode_is_done_and_a_rerun_leaves_one_copy(tmp_path: Path) -> None:
    episode = Recorded({"plan": PLAN, "collection_hash": "cccc"}, _mcap_bytes(tmp_path))
    save_episode(tmp_path, "episode_0000", episode)
    assert episode_done(tmp_path, PLAN, "cccc")
    save_episode(tmp_path, "episode_0000", episode)  # the same episode, run again elsewhere
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == ["episode_0000.json", "episode_0000.mcap"]
    assert episode_done(tmp_path, PLAN, "cccc")
