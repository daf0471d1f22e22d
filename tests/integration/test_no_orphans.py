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


def test_up_started_by_a_tool_stops_when_the_tool_is_killed() -> None:
    """A bench or eval starts ``up`` with its own PID as the launcher; killed, ``up`` stops."""
    up = [sys.executable, "-m", "thrustwalk.cli.main", "up", "--set", f"robot={ROBOT}"]
    up += ["--set", f"zenoh.router_endpoint=tcp/127.0.0.1:{free_port()}"]
    up += ["--set", "services=[gait]"]
    # the tool: a shell that starts up (with its own PID as the launcher) and waits
    script = f'export {PARENT_ENV}=$$; "$@" >/dev/null 2>&1 & wait'
    tool = subprocess.Popen(["sh", "-c", script, "tool", *up], start_new_session=True)
    try:
        assert wait_until(lambda: len(children_of(tool.pid)) == 1, 60.0)  # up itself
        (up_pid,) = children_of(tool.pid)
        assert wait_until(lambda: len(children_of(up_pid)) >= 3, 180.0)  # router, sim, gait
        services = children_of(up_pid)
        os.kill(tool.pid, signal.SIGKILL)
        tool.wait(timeout=10)
        assert wait_until(lambda: not children_of(tool.pid), 30.0), "up outlived its tool"
        assert wait_until(lambda: not children_of(up_pid), 30.0), children_of(up_pid)
        assert not [p for p in services if Path(f"/proc/{p}").exists()]
    finally:
        for pid in children_of(tool.pid):
            for child in children_of(pid):
                os.killpg(child, signal.SIGKILL)
            os.kill(pid, signal.SIGKILL)
        if tool.poll() is None:
            os.killpg(tool.pid, signal.SIGKILL)
