"""What an open dashboard page costs the control loop: lockstep RTF with the page open vs not.

``dashboard_rtf`` (opt-in: ``thrustwalk bench --only dashboard_rtf``; it needs Chromium and
takes minutes). Each trial runs the real lockstep stack (router, gait, MPC, sim; processes on
loopback) for a short trot. In the "open" trials the dashboard runs too, with a Chromium page
connected before the sim starts and the chart refresh at its maximum (``chart_hz =
render_hz``). RTF = sim time / wall time of the state stream. Trials alternate (closed, open,
closed, open, ...) so that a change in machine load hits both sides. The result is the median
of the per-pair ratios open / closed (1.0: free), with each trial's RTF and the 1-min load
average, since on an oversubscribed machine every extra process slows the chain whatever it
does.

Single-pair ratios spread widely on a 2-core machine, hence the median of pairs. The cost is
Chromium's, not the dashboard service's (which runs at ``dashboard.nice``). Without a GPU,
Chromium renders WebGL in software, and viser 1.1.1's on-demand loop keeps drawing for 250 ms
after every scene message (``RENDER_SETTLE_MS`` in its client), so any scene update rate above
~4 Hz is continuous rendering. On a 2-core machine the browser competes with the lockstep
chain. A browser on another machine, the usual set-up, does not.
"""

from __future__ import annotations

import argparse
import os
import statistics
import threading
import time
from typing import Any

from shared.bus import Bus
from shared.config.zenoh import ZenohConfig
from shared.launcher import ProcessGroup, free_port, wait_for_tcp, wait_until
from shared.messages import RobotState
from shared.topics import HEALTH, STATE
from thrustwalk.browser import CHROMIUM, CHROMIUM_ARGS, require_chromium

ROBOT = "rtf"
SIM_S = 6.0  # simulated seconds per trial
PAGE_TIMEOUT_MS = 180_000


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


def _open_page(browser: Any, port: int, health: Any) -> Any:
    """A page on the dashboard, once the service counts it as a client at full chart rate."""
    page = browser.new_page(viewport={"width": 1280, "height": 800})
    page.set_default_timeout(PAGE_TIMEOUT_MS)
    page.goto(f"http://127.0.0.1:{port}")
    page.get_by_role("button", name="Push").wait_for()
    connected = wait_until(
        lambda: (
            (h := health.get()) is not None
            and h.extra.get("clients") == 1.0
            and h.extra.get("chart_hz") == 20.0
        ),
        60.0,
    )
    if not connected:
        raise RuntimeError(f"the dashboard never saw the page: {health.get()}")
    return page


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
            if missing:
                tails = {n: list(c.tail)[-8:] for n, c in group.children.items()}
                raise RuntimeError(f"services {missing} did not come up: {tails}")
            if with_dashboard:
                page = _open_page(browser, port, health)
            group.start_service("sim", argv)
            sim = group.children["sim"].proc
            if not wait_until(lambda: sim.poll() is not None, 600.0) or sim.returncode != 0:
                raise RuntimeError(f"sim failed: {list(group.children['sim'].tail)[-3:]}")
    finally:
        if page is not None:
            page.close()
        group.stop()
    with lock:
        (t0, w0), (t1, w1) = stamps[0], stamps[-1]
    if t1 < SIM_S - 0.01:
        raise RuntimeError(f"the run ended at {t1} s of {SIM_S}")
    return (t1 - t0) / (w1 - w0)


def _measured(with_dashboard: bool, browser: Any, attempts: int = 2) -> float:
    """``trial``, retried once if the stack fails to come up (this measures, not starts)."""
    for attempt in range(attempts):
        try:
            return trial(with_dashboard, browser)
        except RuntimeError as err:
            if attempt == attempts - 1:
                raise
            kind = "with" if with_dashboard else "without"
            print(f"trial {kind} dashboard failed to run, retrying: {str(err)[:400]}")
    raise AssertionError("unreachable")


def bench_dashboard_rtf(args: argparse.Namespace) -> dict[str, Any]:
    """``args.pairs`` alternating closed/open trials: RTFs, load, median per-pair ratio."""
    from playwright.sync_api import sync_playwright  # noqa: PLC0415 (dev dependency)

    require_chromium()
    closed: list[float] = []
    opened: list[float] = []
    loads: list[float] = []
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            for _ in range(args.pairs):
                closed.append(round(_measured(False, browser), 4))
                opened.append(round(_measured(True, browser), 4))
                loads.append(round(os.getloadavg()[0], 2))
        finally:
            browser.close()
    # adjacent trials share the machine's load: compare within pairs, then take the median
    ratios = [o / c for c, o in zip(closed, opened, strict=True)]
    return {
        "dashboard_rtf": {
            "rtf_closed": closed,
            "rtf_open": opened,
            "open_over_closed_median": round(statistics.median(ratios), 4),
            "load1": loads,
            "pairs": args.pairs,
            "cpus": os.cpu_count(),
        }
    }
