"""Record a run, replay it under another robot name, and check what the dashboard receives.

A plant (the fake one: this test is about recording and replay, not physics) publishes for a
few seconds while the recorder records; then ``thrustwalk replay --robot`` republishes the file
to a running dashboard. The replayed state stream must equal the recorded one payload for
payload, keep its timing (scaled by ``--speed``), and the dashboard must have seen the last state
it reads: the dashboard reads ``STATE_MPC``, which replay publishes again on the MPC's ticks only.
"""

from __future__ import annotations

import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from shared.bus import Bus
from shared.config.stack import load_stack
from shared.config.zenoh import ZenohConfig
from shared.launcher import ProcessGroup, free_port, wait_until
from shared.mcap_read import iter_messages, iter_typed
from shared.messages import Health
from shared.topics import HEALTH, STATE

pytestmark = pytest.mark.integration
SOURCE, TARGET = "replaysrc", "replaydst"
SPEED = 2.0


def _argv(endpoint: str, robot: str, *sets: str) -> list[str]:
    out = ["--set", f"zenoh.router_endpoint={endpoint}", "--set", f"robot={robot}"]
    for s in ("lockstep.enabled=false", *sets):
        out += ["--set", s]
    return out


@pytest.fixture
def recording(router_endpoint: str, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """A ~3 s recording of the fake plant under robot SOURCE."""
    path = tmp_path_factory.mktemp("replay") / "run.mcap"
    group = ProcessGroup(out=None)
    argv = _argv(router_endpoint, SOURCE, f"recorder.path={path}")
    with Bus.open(ZenohConfig(router_endpoint=router_endpoint), SOURCE) as bus:
        group.start_service("recorder", argv)
        try:
            assert not bus.wait_alive({"recorder"}, 30.0)
            group.start("sim", [sys.executable, "-m", "tests.e2e.fake_plant", *argv])
            assert not bus.wait_alive({"sim"}, 30.0)
            time.sleep(3.0)
        finally:
            group.stop()
    yield path


def test_replay_reproduces_the_recorded_state_stream(
    recording: Path, router_endpoint: str, zenoh_cfg: ZenohConfig
) -> None:
    recorded = [p for k, _, p in iter_messages(recording) if k == STATE.key(SOURCE)]
    times = [t for k, t, _ in iter_messages(recording) if k == STATE.key(SOURCE)]
    every = load_stack().rates.control_per_mpc
    ticks = [s.tick for _, s in iter_typed(recording, STATE, robot=SOURCE)]
    last_tick = max(t for t in ticks if t % every == 0)
    assert len(recorded) > 1000

    received: list[bytes] = []
    arrivals: list[float] = []
    lock = threading.Lock()

    def on_state(_key: str, payload: bytes) -> None:
        with lock:
            received.append(payload)
            arrivals.append(time.monotonic())

    dashboard_health: list[Health] = []
    group = ProcessGroup(out=None)
    port = free_port()
    with Bus.open(zenoh_cfg, TARGET) as bus:
        bus.subscribe_raw(STATE.key(TARGET), on_state)
        bus.subscribe(HEALTH, dashboard_health.append, service="dashboard")
        bus.declare_alive("listener")
        group.start_service("dashboard", _argv(router_endpoint, TARGET, f"dashboard.port={port}"))
        try:
            assert not bus.wait_alive({"dashboard"}, 60.0)
            cmd = [sys.executable, "-m", "thrustwalk.cli.main", "replay", str(recording)]
            cmd += ["--robot", TARGET, "--speed", str(SPEED), "--wait-for", "dashboard"]
            cmd += ["--wait-for", "listener", "--set", f"zenoh.router_endpoint={router_endpoint}"]
            done = subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=False)
            assert done.returncode == 0, done.stdout + done.stderr
            assert wait_until(lambda: len(received) >= len(recorded), 10.0)
            assert wait_until(
                lambda: (
                    bool(dashboard_health)
                    and dashboard_health[-1].extra.get("state_tick") == last_tick
                ),
                5.0,
            ), "the dashboard never showed the last replayed state"
        finally:
            group.stop()

    assert received == recorded, "replayed state payloads differ from the recording"
    recorded_s = (times[-1] - times[0]) * 1e-9
    replayed_s = arrivals[-1] - arrivals[0]
    assert replayed_s == pytest.approx(recorded_s / SPEED, rel=0.15), (recorded_s, replayed_s)
