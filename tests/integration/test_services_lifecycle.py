"""Every process of the stack starts, handles a tick, and stops cleanly on SIGTERM.

Parametrized over ``configs/stack.yaml`` (plant + services), so it grows with the stack.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import threading
import time

import pytest

from shared.bus import Bus
from shared.config import load_stack
from shared.config.zenoh import ZenohConfig
from shared.launcher import ProcessGroup, wait_until
from shared.messages import Health, RobotState
from shared.topics import HEALTH, STATE
from thrustwalk.benchmarks.sample import sample_state

pytestmark = pytest.mark.integration
STACK = load_stack()
ROBOT = "lifecycle"


@pytest.mark.parametrize("name", STACK.processes)
def test_service_starts_ticks_and_stops(name: str, router_endpoint: str) -> None:
    argv = [
        "--set", f"zenoh.router_endpoint={router_endpoint}",
        "--set", f"robot={ROBOT}",
        "--set", "lockstep.enabled=false",
    ]  # fmt: skip
    group = ProcessGroup(out=None)
    health: dict[str, Health] = {}
    states: list[RobotState] = []
    lock = threading.Lock()
    with Bus.open(ZenohConfig(router_endpoint=router_endpoint), ROBOT) as bus:
        bus.subscribe(HEALTH, lambda h: health.__setitem__(h.service, h), service="*")
        bus.subscribe(STATE, states.append, lock=lock)
        child = group.start_service(name, argv)
        try:
            up = wait_until(
                lambda: name in bus.alive_services(0.3) or child.proc.poll() is not None, 60.0
            )
            assert up and child.proc.poll() is None, "\n".join(child.tail)
            if name == STACK.plant:
                assert wait_until(lambda: len(states) > 10, 30.0), "the plant publishes no state"
            else:
                pub = bus.state_publisher(STACK.rates.control_per_mpc)
                tick = 0

                def handled() -> bool:
                    nonlocal tick
                    tick += 5  # MPC-due ticks too
                    pub.put(sample_state(tick))
                    h = health.get(name)
                    # handled messages, or (a renderer idle without viewers) the newest tick seen
                    return h is not None and (h.handled > 0 or h.extra.get("state_tick", -1) >= 0)

                assert wait_until(handled, 30.0, period_s=0.1), f"{name} handled no state"
            assert child.proc.poll() is None
        finally:
            child.proc.send_signal(signal.SIGTERM)
            t0 = time.monotonic()
            code = child.proc.wait(15.0)
            group.stop()
        assert code == 0, "\n".join(child.tail)
        assert time.monotonic() - t0 < 10.0
        assert wait_until(lambda: name not in bus.alive_services(1.0), 10.0)


@pytest.mark.parametrize("command", [["-m", "services.gait"], ["-m", "thrustwalk.cli.main", "up"]])
def test_missing_credentials_are_one_clear_line_and_exit_2(command: list[str]) -> None:
    done = subprocess.run(
        [sys.executable, *command, "--set", "zenoh.credentials=/nonexistent/credentials.yml"],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert done.returncode == 2, done.stdout + done.stderr
    out = done.stdout + done.stderr
    assert "Traceback" not in out, out
    assert "no Zenoh credentials at /nonexistent/credentials.yml" in out
