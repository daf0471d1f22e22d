"""The recorder's retention inputs: which earlier recordings ``max_total_bytes`` counts."""

from __future__ import annotations

import os
import time
from pathlib import Path

from services.recorder.service import name_glob, recording_path, retained_recordings
from shared.config import StackConfig
from shared.config.recorder import RecorderConfig
from shared.mcap_io import McapFileWriter


def test_name_glob_matches_the_scheme_and_its_rotated_files() -> None:
    assert name_glob("{robot}_%Y%m%d_%H%M%S.mcap", "husky") == "husky_*_*.mcap"
    assert name_glob("{robot}.mcap", "husky") == "husky*.mcap"
    assert name_glob("run%%_%H.mcap", "x") == "run%_*.mcap"


def _complete(path: Path, mtime: float) -> Path:
    w = McapFileWriter(path)
    w.write("thrustwalk/husky/x", 1, b"{}")
    w.close()
    os.utime(path, (mtime, mtime))
    return path


def test_retained_recordings_are_complete_files_of_the_scheme_oldest_first(
    tmp_path: Path,
) -> None:
    cfg = StackConfig(
        robot="husky", recorder=RecorderConfig(out_dir=str(tmp_path), max_total_bytes=1 << 20)
    )
    now = time.time()
    b = _complete(tmp_path / "husky_20300101_000002.mcap", now - 10)
    a = _complete(tmp_path / "husky_20300101_000001.mcap", now - 20)
    a1 = _complete(tmp_path / "husky_20300101_000001_1.mcap", now - 15)
    _complete(tmp_path / "other_20300101_000001.mcap", now - 30)  # another robot's
    (tmp_path / "husky_20300101_000003.mcap").write_bytes(b"\x89MCAP0\r\n")  # killed: kept
    started = time.localtime(now)
    current = recording_path(cfg, 0, started)
    _complete(current, now)
    assert retained_recordings(cfg, current) == [a, a1, b]
    off = StackConfig(robot="husky", recorder=RecorderConfig(out_dir=str(tmp_path)))
    assert retained_recordings(off, current) == []
    explicit = StackConfig(
        robot="husky",
        recorder=RecorderConfig(path=str(tmp_path / "run.mcap"), max_total_bytes=1 << 20),
    )
    assert retained_recordings(explicit, tmp_path / "run.mcap") == []
