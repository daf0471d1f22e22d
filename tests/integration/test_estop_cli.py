"""``thrustwalk estop`` against a real router, a realtime sim and a gait: engage, then release.

The gait walks (trot) from the start; the e-stop takes the legs to the e-stop pose and holds
them there while the gait's commands are refused; the release returns through the stand pose
and the gait's commands are applied again.
"""

from __future__ import annotations

import subprocess
import sys
import time

import pytest

from shared.bus import Bus
from shared.config.zenoh import ZenohConfig
from shared.launcher import ProcessGroup, wait_until
from shared.messages import Health
from shared.topics import HEALTH

pytestmark = pytest.mark.integration
ROBOT = "estoptest"


def _estop(endpoint: str, *extra: str) -> subprocess.CompletedProcess[str]:
    argv = ["estop", "--set", f"zenoh.router_endpoint={endpoint}", "--set", f"robot={ROBOT}"]
    return subprocess.run(
        [sys.executable, "-m", "thrustwalk.cli.main", *argv, "--reason", "test", *extra],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )


def test_estop_engages_and_releases_and_prints_the_plants_reports(router_endpoint: str) -> None:
    group = ProcessGroup(out=None)
    sets = [
        f"zenoh.router_endpoint={router_endpoint}",
        f"robot={ROBOT}",
        "lockstep.enabled=false",
        "sim.settle_s=0.2",
    ]
    argv = [a for s in sets for a in ("--set", s)]
    health: dict[str, Health] = {}
    try:
        with Bus.open(ZenohConfig(router_endpoint=router_endpoint), ROBOT) as bus:
            bus.subscribe(HEALTH, lambda m: health.__setitem__(m.service, m), service="*")
            group.start_service("gait", [*argv, "--scenario", "trot"])
            assert wait_until(lambda: "gait" in bus.alive_services(0.3), 60.0)
            group.start_service("sim", argv)
            assert wait_until(lambda: health.get("sim") is not None, 60.0)
            time.sleep(1.0)  # the gait's commands are applied

            engaged = _estop(router_endpoint, "--timeout", "20")
            assert engaged.returncode == 0, engaged.stdout + engaged.stderr
            lines = engaged.stdout.splitlines()
            assert lines[0] == f"e-stop: engage sent to {ROBOT}"
            assert lines[-1] == "sim: degraded: e-stop engaged (test): holding the e-stop pose"
            sim = health["sim"]
            assert sim.drops.get("cmd/joints:estop", 0) > 0  # the gait's commands are refused

            released = _estop(router_endpoint, "--release", "--timeout", "20")
            assert released.returncode == 0, released.stdout + released.stderr
            lines = released.stdout.splitlines()
            assert lines[0] == f"e-stop: release sent to {ROBOT}"
            # released and back under the controllers (a loaded machine may add deadline misses)
            assert lines[-1].startswith("sim: ") and "e-stop" not in lines[-1], released.stdout
    finally:
        group.stop()


def test_estop_without_a_plant_says_so(router_endpoint: str) -> None:
    out = _estop(router_endpoint, "--timeout", "2")
    assert out.returncode == 1
    assert f"no plant on {ROBOT} reported the engage within 2.0 s" in out.stdout
