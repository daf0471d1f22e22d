"""``stack_realtime``: the realtime stack as a user runs it, measured over a window.

``thrustwalk up`` (``thrustwalk.experiments.live_stack.LiveStack``) with the trot scenario and
the CRD MPC, the dashboard running and no page open; after a warm-up, for ``window_s`` of wall
time:

* from the sim's Health counters (differences over the window): ticks stepped, ``overruns``
  (ticks that started more than one period late; ``overrun_fraction`` = overruns / ticks) and
  ``skipped_ticks`` (ticks given up when the lag passed ``sim.realtime_max_lag_ticks``);
* from the states the sim stepped with (this process subscribes to the state key): the age of
  the joint and thrust commands applied, in ticks, p50/p99/max, and the sim time per wall
  second;
* from the MPC's Health (``fallbacks``) and its diagnostics: how often the CRD MPC fell back
  to nominal, and why (``missing``: no prediction; ``late``: older than ``mpc.crd.max_age_ticks``);
* CPU per process, ``utime + stime`` of each process group from ``/proc`` (``cpu_percent``,
  100 = one core busy), their sum, this harness's own, and the whole machine's;
* each service's handler p50/p99 from its last Health (its last 2000 handled messages);
* how the OS schedules each process's threads (``scheduling``: ``{"SCHED_FIFO 50": 18}``, from
  the stack's ``scheduling`` config, ``shared.scheduling``).

``with_page``: after the closed window, a headless Chromium opens the dashboard, and once the
dashboard counts it as a client and a short settle has passed, the same measurement runs again
(``stack_realtime_page``), with the browser's CPU (every Chromium process) and how often the
page drew its 3D scene (``page_renders_per_s``, three.js's render count) beside it. The
browser runs at ``browser_nice`` (10 by default, reported as ``browser_nice``), below the
real-time control chain and the stack's other processes, as a user's browser on the robot's
computer would be.
"""

from __future__ import annotations

import os
import shlex
import shutil
import tempfile
import threading
import time
from collections import Counter
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from shared.launcher import wait_until
from shared.messages import Health, MpcDiagnostics, RobotState
from shared.scheduling import thread_scheduling
from shared.topics import HEALTH, MPC_DIAGNOSTICS, STATE
from thrustwalk.benchmarks.procstat import (
    CpuMeter,
    ProcStat,
    all_stats,
    group_members,
    tree_members,
)
from thrustwalk.experiments.live_stack import LiveStack, fallback_kind, health_delta, reason_key

#: The stack the users run: ``thrustwalk up --set scenario=scenarios/trot.yaml --set
#: mpc.mode=crd``, with a scenario long enough never to matter.
TROT_CRD = ("scenario=scenarios/trot.yaml", "mpc.mode=crd", "scenario.duration_s=100000")
PAGE_SETTLE_S = 5.0
PAGE_TIMEOUT_MS = 180_000
BROWSER_NICE = 10


def _ages(values: list[int]) -> dict[str, float | int]:
    arr = np.asarray([v for v in values if v >= 0], dtype=np.float64)
    if arr.size == 0:
        return {"p50": -1.0, "p99": -1.0, "max": -1, "n": 0}
    p50, p99 = np.percentile(arr, [50, 99]).tolist()
    return {"p50": float(p50), "p99": float(p99), "max": int(arr.max()), "n": int(arr.size)}


#: Every Chromium process this harness started (through Playwright's driver).
_BROWSER = tree_members(os.getpid(), lambda s: "chrom" in s.comm.lower())


def _machine_ticks() -> tuple[int, int]:
    """(busy, total) jiffies of the whole machine from /proc/stat."""
    with open("/proc/stat", encoding="ascii") as f:
        fields = [int(x) for x in f.readline().split()[1:]]
    idle = fields[3] + (fields[4] if len(fields) > 4 else 0)
    return sum(fields) - idle, sum(fields)


class Probe:
    """Subscriptions that collect a window's states, diagnostics and Health."""

    def __init__(self, stack: LiveStack) -> None:
        assert stack.bus is not None
        self.lock = threading.Lock()
        self.recording = False
        self.joint_age: list[int] = []
        self.thrust_age: list[int] = []
        self.first: tuple[int, float] | None = None
        self.last: tuple[int, float] | None = None
        self.states = 0
        self.fallbacks: Counter[str] = Counter()
        self.reasons: Counter[str] = Counter()
        self.modes: Counter[str] = Counter()
        self.health: dict[str, Health] = {}
        bus = stack.bus
        bus.subscribe(STATE, self._on_state)
        bus.subscribe(MPC_DIAGNOSTICS, self._on_diag)
        bus.subscribe(HEALTH, self._on_health, service="*")

    def _on_state(self, s: RobotState) -> None:
        if not self.recording:
            return
        now = time.monotonic()
        with self.lock:
            self.states += 1
            self.joint_age.append(s.joint_cmd_age_ticks)
            self.thrust_age.append(s.thrust_cmd_age_ticks)
            if self.first is None:
                self.first = (s.tick, now)
            self.last = (s.tick, now)

    def _on_diag(self, d: MpcDiagnostics) -> None:
        if not self.recording:
            return
        with self.lock:
            self.modes[d.mode_used] += 1
            if d.fallback_reason:
                self.fallbacks[fallback_kind(d.fallback_reason)] += 1
                self.reasons[reason_key(d.fallback_reason)] += 1

    def _on_health(self, h: Health) -> None:
        with self.lock:
            self.health[h.service] = h

    def reset(self) -> None:
        """Forget the previous window's samples."""
        with self.lock:
            self.joint_age, self.thrust_age = [], []
            self.first = self.last = None
            self.states = 0
            self.fallbacks, self.reasons, self.modes = Counter(), Counter(), Counter()

    def health_snapshot(self) -> dict[str, Health]:
        """The newest Health of every service."""
        with self.lock:
            return dict(self.health)


def _merged(counts: Iterable[dict[str, int]]) -> dict[str, int]:
    out: Counter[str] = Counter()
    for c in counts:
        out.update(c)
    return dict(out)


def _cpu_sets(
    stack: LiveStack, browser: bool
) -> dict[str, Callable[[list[ProcStat]], list[ProcStat]]]:
    sets = {name: group_members(pid) for name, pid in stack.pids().items()}
    if stack.up_pid is not None:
        sets["up"] = group_members(stack.up_pid)
    me = os.getpid()
    sets["harness"] = lambda stats: [s for s in stats if s.pid == me]
    if browser:
        sets["browser"] = _BROWSER
        sets["playwright_driver"] = tree_members(me, lambda s: s.comm == "node")
    return sets


def measure_window(
    stack: LiveStack,
    probe: Probe,
    window_s: float,
    *,
    browser: bool = False,
    page_renders: Callable[[], int] | None = None,
) -> dict[str, Any]:
    """One measured window on the running stack (see the module docstring); ``page_renders``:
    how many times the page has drawn its 3D scene so far."""
    cfg = stack.cfg
    meter = CpuMeter(_cpu_sets(stack, browser))
    renders0 = page_renders() if page_renders is not None else 0
    probe.reset()
    h0 = probe.health_snapshot()
    m0 = _machine_ticks()
    meter.start(time.monotonic())
    probe.recording = True
    t0 = time.monotonic()
    while time.monotonic() - t0 < window_s:
        stack.check_running()
        time.sleep(min(0.5, max(0.0, window_s - (time.monotonic() - t0))))
    probe.recording = False
    cpu = meter.stop(time.monotonic())
    renders = page_renders() - renders0 if page_renders is not None else None
    m1 = _machine_ticks()
    time.sleep(0.6)  # one more Health period: the counters of the window's end
    h1 = probe.health_snapshot()
    ticks = health_delta(h0, h1, cfg.plant, "handled")
    overruns = health_delta(h0, h1, cfg.plant, "overruns")
    processes = {n: cpu[n] for n in stack.pids()}
    with probe.lock:
        first, last = probe.first, probe.last
        out: dict[str, Any] = {
            "window_s": round(meter.wall_s, 2),
            "ticks": ticks,
            "overruns": overruns,
            "overrun_fraction": round(overruns / ticks, 5)
            if ticks and overruns is not None
            else None,
            "skipped_ticks": health_delta(h0, h1, cfg.plant, "skipped_ticks"),
            "states_received": probe.states,
            "rtf": round((last[0] - first[0]) * cfg.rates.control_dt_s / (last[1] - first[1]), 4)
            if first and last and last[1] > first[1]
            else None,
        }
        ja, ta = _ages(probe.joint_age), _ages(probe.thrust_age)
        out.update(
            {
                "joint_cmd_age_ticks_p50": ja["p50"],
                "joint_cmd_age_ticks_p99": ja["p99"],
                "joint_cmd_age_ticks_max": ja["max"],
                "thrust_cmd_age_ticks_p50": ta["p50"],
                "thrust_cmd_age_ticks_p99": ta["p99"],
                "thrust_cmd_age_ticks_max": ta["max"],
                "crd_fallbacks": probe.fallbacks["missing"] + probe.fallbacks["late"],
                "crd_fallbacks_by_kind": dict(probe.fallbacks),
                "crd_fallback_reasons": dict(probe.reasons.most_common(5)),
                "mpc_fallbacks_health": health_delta(h0, h1, "mpc", "fallbacks"),
                "mpc_solves": health_delta(h0, h1, "mpc", "solves"),
                "mpc_modes_used": dict(probe.modes),
                "crd_predictions": health_delta(h0, h1, "crd", "predictions"),
            }
        )
    out["cpu_percent_total"] = round(sum(processes.values()) + cpu.get("up", 0.0), 1)
    out["cpu_percent"] = {**processes, "up": cpu.get("up", 0.0)}
    out["harness_cpu_percent"] = cpu["harness"]
    if browser:
        out["browser_cpu_percent"] = cpu["browser"]
        out["playwright_driver_cpu_percent"] = cpu["playwright_driver"]
        if renders is not None:
            out["page_renders_per_s"] = round(renders / meter.wall_s, 1)
        out["browser_scheduling"] = _merged(thread_scheduling(s.pid) for s in _BROWSER(all_stats()))
    busy, total = m1[0] - m0[0], m1[1] - m0[1]
    ncpu = os.cpu_count() or 1
    out["machine_cpu_percent"] = round(100.0 * ncpu * busy / total, 1) if total > 0 else None
    out["cpus"] = ncpu
    out["load1"] = round(os.getloadavg()[0], 2)
    out["scheduling"] = {name: thread_scheduling(pid) for name, pid in stack.pids().items()}
    out["handler_us"] = {
        name: {"p50": h.handler_us_p50, "p99": h.handler_us_p99, "loop_hz": round(h.loop_hz, 1)}
        for name, h in sorted(h1.items())
    }
    out["drops"] = {
        name: sum(h.drops.values()) - sum(h0[name].drops.values())
        for name, h in sorted(h1.items())
        if name in h0 and h.drops
    }
    return out


def _wait_warm(stack: LiveStack, probe: Probe, warmup_s: float) -> None:
    """Let the stack run ``warmup_s`` after it came up, with Health from the plant and MPC."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < warmup_s:
        stack.check_running()
        time.sleep(0.2)
    needed = {stack.cfg.plant, *stack.cfg.services}
    if not wait_until(lambda: needed <= set(probe.health_snapshot()), 30.0):
        raise RuntimeError(f"no Health from {needed - set(probe.health_snapshot())}")


def niced_executable(executable: Path, nice: int, folder: Path) -> Path:
    """A script in ``folder`` that runs ``executable`` (with its arguments) at ``nice``, as a
    user's program: without CAP_SYS_NICE (``setpriv``), so it cannot raise its threads'
    priority again (Chromium, run as root, resets its threads to nice 0 and its compositor
    to -8)."""
    script = folder / f"{executable.name}-nice{nice}"
    setpriv = shutil.which("setpriv")
    drop = f"{shlex.quote(setpriv)} --bounding-set -sys_nice " if setpriv else ""
    target = shlex.quote(str(executable))
    script.write_text(f'#!/bin/sh\nexec nice -n {nice} {drop}{target} "$@"\n')
    script.chmod(0o755)
    return script


@contextmanager
def dashboard_page(stack: LiveStack, probe: Probe, nice: int = BROWSER_NICE) -> Iterator[Any]:
    """A headless Chromium page (every process of it at ``nice``) on the dashboard, once the
    dashboard counts it as a client."""
    from playwright.sync_api import sync_playwright  # noqa: PLC0415 (dev dependency)

    from thrustwalk.browser import CHROMIUM, CHROMIUM_ARGS, require_chromium  # noqa: PLC0415

    require_chromium()
    with tempfile.TemporaryDirectory(prefix="thrustwalk-browser-") as tmp, sync_playwright() as pw:
        executable = niced_executable(CHROMIUM, nice, Path(tmp)) if nice else CHROMIUM
        browser = pw.chromium.launch(executable_path=str(executable), args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": 1280, "height": 800})
            page.set_default_timeout(PAGE_TIMEOUT_MS)
            page.goto(stack.url)
            page.get_by_role("button", name="Push").wait_for()

            def connected() -> bool:
                h = probe.health_snapshot().get("dashboard")
                return h is not None and h.extra.get("clients", 0.0) >= 1.0

            if not wait_until(connected, 60.0):
                raise RuntimeError("the dashboard never counted the page as a client")
            yield page
            page.close()
        finally:
            browser.close()


#: three.js's count of scene renders in the page (viser exposes its renderer's ``info``).
RENDERS_JS = "() => window.__viserTestpoints?.rendererInfo?.render?.frame ?? -1"


def _renders(page: Any) -> int:
    return int(page.evaluate(RENDERS_JS))


def run_realtime(
    *,
    window_s: float,
    warmup_s: float,
    with_page: bool,
    overrides: tuple[str, ...] = (),
    browser_nice: int = BROWSER_NICE,
    log_out: Any = None,
) -> dict[str, Any]:
    """``stack_realtime`` (and ``stack_realtime_page`` when ``with_page``) on one stack."""
    out: dict[str, Any] = {}
    with LiveStack((*TROT_CRD, *overrides), robot="bench_rt", log_out=log_out) as stack:
        probe = Probe(stack)
        _wait_warm(stack, probe, warmup_s)
        closed = measure_window(stack, probe, window_s)
        out["stack_realtime"] = {"warmup_s": warmup_s, **closed}
        if with_page:
            with dashboard_page(stack, probe, browser_nice) as page:
                time.sleep(PAGE_SETTLE_S)
                opened = measure_window(
                    stack, probe, window_s, browser=True, page_renders=lambda: _renders(page)
                )
            out["stack_realtime_page"] = {
                "settle_s": PAGE_SETTLE_S,
                "browser_nice": browser_nice,
                **opened,
            }
        pids = stack.pids()
    out["stack_realtime"]["processes"] = sorted(pids)
    return out
