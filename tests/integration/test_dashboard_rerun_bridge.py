"""The rerun bridge as a process: loopback-only viewer ports, frames logged from live state."""

from __future__ import annotations

import sys
import time
import urllib.request
from pathlib import Path

import pytest

from shared.bus import Bus
from shared.config.zenoh import ZenohConfig
from shared.launcher import ProcessGroup, free_port, wait_until
from shared.messages import Health
from shared.topics import HEALTH

pytestmark = pytest.mark.integration
ROBOT = "rerunbridge"


def listening_addresses(port: int) -> set[str]:
    """Local IPv4 addresses with a LISTEN socket on ``port`` (from /proc/net/tcp)."""
    out = set()
    for line in Path("/proc/net/tcp").read_text().splitlines()[1:]:
        local, state = line.split()[1], line.split()[3]
        addr, hexport = local.split(":")
        if state == "0A" and int(hexport, 16) == port:
            octets = [str(int(addr[i : i + 2], 16)) for i in (6, 4, 2, 0)]
            out.add(".".join(octets))
    return out


def test_bridge_serves_on_loopback_and_logs_live_frames(
    router_endpoint: str, zenoh_cfg: ZenohConfig
) -> None:
    grpc_port, web_port = free_port(), free_port()
    argv = ["--set", f"zenoh.router_endpoint={router_endpoint}", "--set", f"robot={ROBOT}"]
    for s in (
        "lockstep.enabled=false",
        f"dashboard.rerun_grpc_port={grpc_port}",
        f"dashboard.rerun_web_port={web_port}",
    ):
        argv += ["--set", s]
    group = ProcessGroup(out=None)
    health: list[Health] = []
    with Bus.open(zenoh_cfg, ROBOT) as bus:
        bus.subscribe(HEALTH, health.append, service="rerun")
        try:
            group.start("sim", [sys.executable, "-m", "tests.e2e.fake_plant", *argv])
            group.start("rerun", [sys.executable, "-m", "web.rerun_bridge", *argv])
            missing = bus.wait_alive({"sim", "rerun"}, 120.0, abort=lambda: bool(group.exited()))
            assert not missing, [list(c.tail) for c in group.children.values()]
            assert listening_addresses(grpc_port) == {"127.0.0.1"}
            assert listening_addresses(web_port) == {"127.0.0.1"}
            with urllib.request.urlopen(f"http://127.0.0.1:{web_port}/", timeout=30) as resp:
                assert resp.status == 200
            assert wait_until(lambda: bool(health) and health[-1].extra["logged"] > 20, 60.0)
            first = health[-1].extra["logged"]
            time.sleep(2.0)
            assert health[-1].extra["logged"] > first, "the bridge stopped logging"
            assert health[-1].status == "ok"
        finally:
            group.stop()
    assert group.children["rerun"].proc.returncode == 0
    # The viewer (the rerun binary, a child of the rerun_cli wrapper) went with the bridge.
    assert wait_until(lambda: not listening_addresses(grpc_port), 10.0), "the viewer still serves"
    assert not listening_addresses(web_port)
