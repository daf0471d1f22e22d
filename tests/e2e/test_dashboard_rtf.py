"""The dashboard never slows control: lockstep RTF with the page open vs without it.

Each trial runs the real lockstep stack (router, gait, MPC, sim) for a short trot. In the
"open" trials the dashboard runs too, with a Chromium page connected before the sim starts and
chart refresh at its maximum (``chart_hz = render_hz``). RTF = sim time / wall time of the state
stream. Trials alternate (closed, open, closed, open, ...) so that a change in machine load hits
both sides; the median of the per-pair ratios is compared (``THRUSTWALK_RTF_PAIRS`` pairs). Numbers are printed for the report (``-s``).

A measurement, so it is marked ``perf`` and left out of ``./dev test``: run it with
``.venv/bin/pytest -m perf -s tests/e2e/test_dashboard_rtf.py`` on a quiet machine. Measured
2026-12-12 (idle, default peer transport), session 2: median per-pair drop 19.5 % over 5 pairs
(closed 0.35-0.42, open 0.30-0.38). Session 3, after the gait tick got ~0.6x cheaper (the gait
is on the lockstep chain's critical path): 2.8 % and -1.5 % (5 pairs each; closed 0.47-0.63,
open 0.45-0.66) and 4.8 % (3 pairs). Single pair ratios ranged 0.87-1.26, hence the median.

Where the cost is (measured 2026-12-12, /proc CPU times per process during a trial): Chromium,
not the dashboard service (which runs at ``dashboard.nice``). Without a GPU, Chromium renders
WebGL in software, and viser 1.1.1's on-demand loop keeps drawing for 250 ms after every scene
message (``RENDER_SETTLE_MS`` in its client): any scene update rate above ~4 Hz is continuous
rendering. A page with no data at all costs 0.25-0.64 of a core (0.21 with the canvas hidden);
one box moved at 2-20 Hz in an otherwise empty viser scene costs 1.0-1.5 cores; in a trial
Chromium used 14-16 CPU-s per ~25 s whatever the chart rate (20 or 0.5 Hz), the scene rate (20
or 2 Hz) or ``?fixedDpr=0.5``. So on a 2-core machine the browser competes with the lockstep
chain; a browser on another machine (the usual set-up: the page is remote) does not.
"""

from __future__ import annotations

import os
import statistics
import threading
import time
from typing import Any

import pytest
from playwright.sync_api import sync_playwright

from shared.bus import Bus
from shared.config.zenoh import ZenohConfig
from shared.launcher import ProcessGroup, free_port, wait_for_tcp, wait_until
from shared.messages import RobotState
from shared.topics import HEALTH, STATE
from tests.e2e.conftest import ARTIFACTS, CHROMIUM, CHROMIUM_ARGS, PAGE_TIMEOUT_MS

pytestmark = [pytest.mark.e2e, pytest.mark.slow, pytest.mark.perf]
ROBOT = "rtf"
SIM_S = 6.0
PAIRS = int(os.environ.get("THRUSTWALK_RTF_PAIRS", "5"))
MAX_DROP = 0.10
# The dashboard and Chromium need CPU; on an oversubscribed machine every extra process slows
# the lockstep chain whatever it does, so the comparison says nothing about the dashboard.
# The test's own stack keeps the load near 5 on 2 cores (measured in CI: 4.8).
OVERLOAD_PER_CORE = 3.0


def _argv(endpoint: str, port: int, services: str) -> list[str]:
    out = ["--scenario", "trot"]
    for s in (
        f"zenoh.router_endpoint={endpoint}",
        f"robot={ROBOT}",
        "lockstep.enabled=true",
        f"scenario.duration_s={SIM_S}",
        f"services=[{services}]",
        f"dashboard.port={port}",
        "dashboard.render_hz=20",
        "dashboard.chart_hz=20",  # the page's refresh slider starts at its maximum
    ):
        out += ["--set", s]
    return out


def trial(with_dashboard: bool, browser: Any) -> float:
    """One lockstep run; its RTF from the state stream."""
    endpoint, port = f"tcp/127.0.0.1:{free_port()}", free_port()
    services = "gait,mpc,dashboard" if with_dashboard else "gait,mpc"
    argv = _argv(endpoint, port, services)
    group = ProcessGroup(out=None)
    stamps: list[tuple[float, float]] = []
    lock = threading.Lock()

    def on_state(s: RobotState) -> None:
        with lock:
            stamps.append((s.t_s, time.monotonic()))

    page = None
    try:
        group.start_service("router", argv)
        wait_for_tcp(endpoint, 30.0)
        with Bus.open(ZenohConfig(router_endpoint=endpoint), ROBOT) as bus:
            bus.subscribe(STATE, on_state)
            health = bus.latest(HEALTH, service="dashboard")
            names = services.split(",")
            for name in names:
                group.start_service(name, argv)
            missing = bus.wait_alive(set(names), 180.0, abort=lambda: bool(group.exited()))
            assert not missing, {n: list(c.tail)[-8:] for n, c in group.children.items()}
            if with_dashboard:
                page = browser.new_page(viewport={"width": 1280, "height": 800})
                page.set_default_timeout(PAGE_TIMEOUT_MS)
                page.goto(f"http://127.0.0.1:{port}")
                page.get_by_role("button", name="Push").wait_for()
                assert wait_until(
                    lambda: (
                        (h := health.get()) is not None
                        and h.extra.get("clients") == 1.0
                        and h.extra.get("chart_hz") == 20.0
                    ),
                    60.0,
                ), health.get()
            group.start_service("sim", argv)
            assert wait_until(lambda: group.children["sim"].proc.poll() is not None, 600.0)
            assert group.children["sim"].proc.returncode == 0, list(group.children["sim"].tail)[-3:]
            if page is not None:
                page.screenshot(path=str(ARTIFACTS / "dashboard_rtf.png"))
    finally:
        if page is not None:
            page.close()
        group.stop()
    with lock:
        (t0, w0), (t1, w1) = stamps[0], stamps[-1]
    assert t1 >= SIM_S - 0.01, f"the run ended at {t1} s"
    return (t1 - t0) / (w1 - w0)


def measured(with_dashboard: bool, browser: Any, attempts: int = 2) -> float:
    """``trial``, retried once if the stack fails to come up (this test measures, not starts)."""
    for attempt in range(attempts):
        try:
            return trial(with_dashboard, browser)
        except AssertionError as err:
            if attempt == attempts - 1:
                raise
            kind = "with" if with_dashboard else "without"
            print(f"trial {kind} dashboard failed to run, retrying: {str(err)[:400]}")
    raise AssertionError("unreachable")


@pytest.mark.timeout(3600)
def test_dashboard_open_costs_less_than_10_percent_of_lockstep_rtf() -> None:
    ARTIFACTS.mkdir(exist_ok=True)
    closed: list[float] = []
    opened: list[float] = []
    loads: list[float] = []
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            for _ in range(PAIRS):
                closed.append(measured(False, browser))
                opened.append(measured(True, browser))
                loads.append(os.getloadavg()[0])
                print(f"rtf closed {closed[-1]:.3f}  open {opened[-1]:.3f}  load {loads[-1]:.1f}")
        finally:
            browser.close()
    # adjacent trials share the machine's load: compare within pairs, then take the median
    ratios = [o / c for c, o in zip(closed, opened, strict=True)]
    drop = 1.0 - statistics.median(ratios)
    print(
        f"RTF without dashboard {closed}, with the page open {opened}: "
        f"median per-pair drop {drop:.1%} ({PAIRS} pairs)"
    )
    limit = OVERLOAD_PER_CORE * (os.cpu_count() or 1)
    if drop >= MAX_DROP and statistics.median(loads) > limit:
        pytest.skip(
            f"inconclusive: drop {drop:.1%} with the machine oversubscribed "
            f"(median 1-min load {statistics.median(loads):.1f} > {limit:.0f})"
        )
    assert drop < MAX_DROP, (closed, opened, loads)
