"""``thrustwalk up`` brings the router and a service up, ``status`` sees it, Ctrl-C cleans up."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from shared.launcher import free_port, wait_until

pytestmark = pytest.mark.integration
THRUSTWALK = str(Path(sys.executable).parent / "thrustwalk")


def _processes_mentioning(text: str) -> list[int]:
    """PIDs whose command line contains ``text`` (our unique router port)."""
    pids = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                cmdline = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode()
            except OSError:
                continue
            if text in cmdline and int(entry.name) != os.getpid():
                pids.append(int(entry.name))
    return pids


def test_up_status_and_ctrl_c_leave_no_process() -> None:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    sets = ["--set", f"zenoh.router_endpoint={endpoint}", "--set", "services=[]"]
    up = subprocess.Popen(
        [THRUSTWALK, "up", *sets],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )
    lines: list[str] = []

    def pump() -> None:
        assert up.stdout is not None
        lines.extend(line.rstrip() for line in up.stdout)

    reader = threading.Thread(target=pump, daemon=True)
    reader.start()
    try:
        assert wait_until(lambda: any("all alive" in ln for ln in lines), 90.0), "\n".join(lines)
        status = subprocess.run(
            [THRUSTWALK, "status", "--json", *sets], capture_output=True, text=True, check=False
        )
        assert status.returncode == 0, status.stdout + status.stderr
        table = json.loads(status.stdout)["services"]
        assert table["router"]["alive"] and table["sim"]["alive"] and table["up"]["alive"]
        sim = table["sim"]
        # a machine too loaded to keep 500 Hz says so (deadline misses), nothing else
        assert sim["status"] == "ok" or sim["detail"].startswith("deadline misses"), sim
        assert _processes_mentioning(endpoint), "no child processes found"
    finally:
        up.send_signal(signal.SIGINT)
        code = up.wait(30.0)
        reader.join(5.0)
    assert code == 0, "\n".join(lines)
    assert wait_until(lambda: not _processes_mentioning(endpoint), 10.0), _processes_mentioning(
        endpoint
    )
