"""A ``spawn_pool`` worker stops, running its ``finally``, when its parent is SIGKILLed."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from shared.launcher import wait_until

pytestmark = pytest.mark.integration

_PARENT = """
import sys, time
from thrustwalk.worker_pool import spawn_pool
from tests.integration.test_worker_pool import hold
pool = spawn_pool(1)
pool.submit(hold, sys.argv[1])
time.sleep(3600)
"""


def hold(log_path: str) -> None:
    """The job: log its pid, wait, and log its clean-up (an episode's ``finally`` stops a stack)."""
    log = Path(log_path)
    log.write_text(f"started {os.getpid()}\n")
    try:
        time.sleep(3600)
    finally:
        with log.open("a") as f:
            f.write("cleaned\n")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # A zombie still answers signal 0; it has exited all the same.
    stat = Path(f"/proc/{pid}/stat")
    return stat.is_file() and stat.read_text().rsplit(")", 1)[1].split()[0] != "Z"


def test_worker_cleans_up_and_exits_when_its_parent_is_killed(tmp_path: Path) -> None:
    log = tmp_path / "job.log"
    root = Path(__file__).resolve().parents[2]
    parent = subprocess.Popen([sys.executable, "-c", _PARENT, str(log)], cwd=root)
    try:
        assert wait_until(lambda: log.is_file() and "started" in log.read_text(), 60.0)
        worker = int(log.read_text().split()[1])
        assert _alive(worker)
        parent.send_signal(signal.SIGKILL)
        parent.wait(10.0)
        assert wait_until(lambda: not _alive(worker), 20.0), "orphaned worker kept running"
        assert log.read_text().splitlines()[-1] == "cleaned"
    finally:
        parent.kill()
        parent.wait(10.0)
