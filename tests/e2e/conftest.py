"""Browser-test fixtures: the real stack on a private router, and a headless Debian Chromium.

The stack runs on the wall clock (realtime, like ``thrustwalk up``): router, sim, gait, CRD,
MPC and the dashboard, on free ports, under a private robot name. Chromium is Debian's (``apt-get
install chromium``) driven by Playwright; nothing is downloaded. Software WebGL on a loaded
2-core machine is slow, so page timeouts are generous.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest
from playwright.sync_api import sync_playwright

from shared.bus import Bus
from shared.config.zenoh import ZenohConfig
from shared.launcher import ProcessGroup, free_port, wait_for_tcp
from shared.messages import MpcDiagnostics, RobotState
from shared.topics import MPC_DIAGNOSTICS, STATE
from thrustwalk.browser import CHROMIUM, CHROMIUM_ARGS

ARTIFACTS = Path(__file__).resolve().parents[2] / "artifacts"
ROBOT = "e2e"
PAGE_TIMEOUT_MS = 180_000
SERVICES = ("gait", "crd", "mpc", "dashboard")


@dataclass
class Stack:
    """A running stack: its router endpoint, the dashboard URL, and a bus that records states."""

    endpoint: str
    url: str
    bus: Bus
    group: ProcessGroup
    states: list[RobotState] = field(default_factory=list)
    mpc: list[MpcDiagnostics] = field(default_factory=list)
    lock: threading.Lock = field(default_factory=threading.Lock)

    def on_state(self, s: RobotState) -> None:
        with self.lock:
            self.states.append(s)

    def on_mpc(self, m: MpcDiagnostics) -> None:
        with self.lock:
            self.mpc.append(m)


def stack_argv(endpoint: str, dashboard_port: int, *sets: str) -> list[str]:
    """Config arguments for every process of a browser-test stack."""
    out = ["--scenario", "stand"]
    for s in (
        f"zenoh.router_endpoint={endpoint}",
        f"robot={ROBOT}",
        "lockstep.enabled=false",
        f"services=[{','.join(SERVICES)}]",
        f"dashboard.port={dashboard_port}",
        *sets,
    ):
        out += ["--set", s]
    return out


@pytest.fixture(scope="module")
def stack() -> Iterator[Stack]:
    """Router, sim, gait, MPC and dashboard as processes (realtime); stopped after the module."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    port = free_port()
    argv = stack_argv(endpoint, port)
    group = ProcessGroup(out=None)
    try:
        group.start_service("router", argv)
        wait_for_tcp(endpoint, 30.0)
        with Bus.open(ZenohConfig(router_endpoint=endpoint), ROBOT) as bus:
            st = Stack(endpoint, f"http://127.0.0.1:{port}", bus, group)
            bus.subscribe(STATE, st.on_state)
            bus.subscribe(MPC_DIAGNOSTICS, st.on_mpc)
            for name in ("sim", *SERVICES):
                group.start_service(name, argv)
            missing = bus.wait_alive({"sim", *SERVICES}, 180.0, abort=lambda: bool(group.exited()))
            if missing or group.exited():
                tails = {n: list(c.tail)[-5:] for n, c in group.children.items()}
                pytest.fail(f"stack not up: missing {missing}, exited {group.exited()}: {tails}")
            yield st
    finally:
        group.stop()


@pytest.fixture(scope="module")
def page(stack: Stack) -> Iterator[Any]:
    """The dashboard open in headless Chromium, once its controls have rendered."""
    if not CHROMIUM.exists():
        pytest.fail(f"{CHROMIUM} missing: apt-get update && apt-get install -y chromium")
    ARTIFACTS.mkdir(exist_ok=True)
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            pg = browser.new_page(viewport={"width": 1280, "height": 800})
            pg.set_default_timeout(PAGE_TIMEOUT_MS)
            pg.goto(stack.url)
            pg.get_by_role("button", name="Push").wait_for()
            # viser's "software WebGL" toast would cover part of every screenshot
            for close in pg.locator(".mantine-Notification-closeButton").all():
                close.click(force=True)
            yield pg
        finally:
            browser.close()
