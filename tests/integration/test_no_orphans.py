"""A launcher killed with SIGKILL leaves no process behind: every child watches its parent."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from shared.launcher import free_port, wait_until
from shared.parent import PARENT_ENV

pytestmark = pytest.mark.integration
ROBOT = "orphans"


def children_of(launcher_pid: int) -> list[int]:
    """PIDs whose environment names ``launcher_pid`` as their launcher (alive or zombie-free)."""
    want = f"{PARENT_ENV}={launcher_pid}".encode()
    found = []
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            if want in (proc / "environ").read_bytes().split(b"\0"):
                found.append(int(proc.name))
        except (FileNotFoundError, PermissionError, ProcessLookupError):
            continue
    return found


@pytest.mark.parametrize("command", ["up", "run"])
def test_sigkill_of_the_launcher_stops_every_service(command: str) -> None:
    argv = [sys.executable, "-m", "thrustwalk.cli.main", command, "--set", f"robot={ROBOT}"]
    if command == "run":  # an episode picks its own router port
        argv += ["trot", "--controller", "nominal", "--duration", "600"]
    else:
        argv += ["--set", f"zenoh.router_endpoint=tcp/127.0.0.1:{free_port()}"]
        argv += ["--set", "services=[gait, mpc]"]
    launcher = subprocess.Popen(
        argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    try:
        # router, sim, gait and mpc; `run` picks its own router port, so count processes
        assert wait_until(lambda: len(children_of(launcher.pid)) >= 4, 180.0)
        assert wait_until(lambda: launcher.poll() is not None, 3.0) is False  # running
        os.kill(launcher.pid, signal.SIGKILL)
        launcher.wait(timeout=10)
        assert wait_until(lambda: not children_of(launcher.pid), 30.0), children_of(launcher.pid)
    finally:
        for pid in children_of(launcher.pid):
            os.killpg(pid, signal.SIGKILL)
        if launcher.poll() is None:
            os.killpg(launcher.pid, signal.SIGKILL)
