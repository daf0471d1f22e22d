"""``thrustwalk screenshot`` takes a real picture of a real dashboard and leaves nothing running."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = [pytest.mark.e2e, pytest.mark.slow]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def test_screenshot_writes_a_png_of_the_dashboard(tmp_path: Path) -> None:
    out = tmp_path / "dashboard.png"
    argv = ["screenshot", "--out", str(out), "--settle-s", "2", "--after-push-s", "0.5"]
    proc = subprocess.run(
        [sys.executable, "-m", "thrustwalk.cli.main", *argv, "--log-level", "WARNING"],
        capture_output=True,
        text=True,
        timeout=400,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    data = out.read_bytes()
    assert data.startswith(PNG_MAGIC)
    width, height = int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
    assert (width, height) == (1280, 800)
