"""``thrustwalk up`` restarts what dies or hangs: a killed service and a killed router come back,
counted (the plant makes its controlled stop while the router is gone), and so does a frozen
service, killed once it stopped reporting."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from shared.launcher import free_port, wait_until

pytestmark = [pytest.mark.integration, pytest.mark.slow]
CLI = [sys.executable, "-m", "thrustwalk.cli.main"]


def _pids(module: str, endpoint: str) -> list[int]:
    """PIDs of ``python -m MODULE`` processes of this test's stack (its router port)."""
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                cmd = (entry / "cmdline").read_bytes().split(b"\0")
            except OSError:
                continue
            if module.encode() in cmd and any(endpoint.encode() in c for c in cmd):
                out.append(int(entry.name))
    return out


def _status(sets: list[str]) -> dict[str, Any]:
    proc = subprocess.run(
        [*CLI, "status", "--json", "--window", "1.5", *sets],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    try:  # nothing to parse while the router is down (the client cannot connect)
        services: dict[str, Any] = json.loads(proc.stdout)["services"]
    except (json.JSONDecodeError, KeyError):
        return {}
    return services


def _stop(up: subprocess.Popen[bytes]) -> None:
    """SIGINT ``up`` as a user's Ctrl-C; its process group killed if it is not gone in 30 s."""
    up.send_signal(signal.SIGINT)
    try:
        up.wait(timeout=30)
    except subprocess.TimeoutExpired:
        os.killpg(up.pid, signal.SIGKILL)


def test_killed_service_and_router_are_restarted_and_counted() -> None:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    sets = ["--set", f"zenoh.router_endpoint={endpoint}", "--set", "services=[gait]"]
    sets += ["--set", "supervisor.backoff_initial_s=0.2"]
    up = subprocess.Popen(
        [*CLI, "up", *sets, "--log-level", "WARNING"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )

    def all_alive() -> bool:
        table = _status(sets)
        return all(table.get(n, {}).get("alive") for n in ("router", "sim", "gait"))

    try:
        assert wait_until(all_alive, 180.0, period_s=1.0)
        (gait,) = _pids("services.gait", endpoint)
        os.kill(gait, signal.SIGKILL)
        assert wait_until(lambda: _pids("services.gait", endpoint) not in ([], [gait]), 60.0)
        assert wait_until(all_alive, 120.0, period_s=1.0)
        table = _status(sets)
        assert table["up"]["extra"]["restarts.gait"] == 1.0
        assert table["up"]["status"] == "degraded"
        assert "gait x1" in table["up"]["detail"]

        (router,) = _pids("services.router", endpoint)
        os.kill(router, signal.SIGKILL)
        assert wait_until(lambda: _pids("services.router", endpoint) not in ([], [router]), 60.0)
        assert wait_until(all_alive, 180.0, period_s=1.0)  # the peers rejoined the new router
        assert _status(sets)["up"]["extra"]["restarts.router"] == 1.0

        def released_after_router_stop() -> bool:  # the plant stopped without it, then resumed
            extra = _status(sets).get("sim", {}).get("extra", {})
            return bool(extra.get("router_lost_stops") == 1.0 and extra["estop_engaged"] == 0.0)

        assert wait_until(released_after_router_stop, 30.0, period_s=1.0), _status(sets)["sim"]
    finally:
        _stop(up)
    assert wait_until(
        lambda: not any(_pids(m, endpoint) for m in ("services.router", "services.sim")), 30.0
    )


def test_a_frozen_service_is_killed_once_silent_and_restarted(tmp_path: Path) -> None:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    sets = ["--set", f"zenoh.router_endpoint={endpoint}", "--set", "services=[gait]"]
    sets += ["--set", "supervisor.backoff_initial_s=0.2", "--set", "supervisor.silent_timeout_s=2"]
    log_path = tmp_path / "up.log"
    with log_path.open("w") as log:
        up = subprocess.Popen(
            [*CLI, "up", *sets], stdout=log, stderr=subprocess.STDOUT, start_new_session=True
        )
    try:
        assert wait_until(lambda: "all alive" in log_path.read_text(), 180.0)
        (gait,) = _pids("services.gait", endpoint)
        os.kill(gait, signal.SIGSTOP)
        assert wait_until(lambda: _pids("services.gait", endpoint) not in ([], [gait]), 60.0)
        assert wait_until(lambda: _status(sets).get("gait", {}).get("alive"), 120.0, 1.0)
        text = log_path.read_text()
        assert f"gait (pid {gait}) hung: no Health for" in text, text[-3000:]
        assert _status(sets)["up"]["extra"]["restarts.gait"] == 1.0
    finally:
        _stop(up)
    modules = ("services.router", "services.sim", "services.gait")
    assert wait_until(lambda: not any(_pids(m, endpoint) for m in modules), 30.0)
