"""SIGKILL each process of the live stack under ``thrustwalk up`` and watch the robot.

The stack runs as a user starts it (:class:`LiveStack`: ``up``, realtime, private ports). For
each target in turn, after ``settle_s`` of undisturbed running, its process gets SIGKILL; the
trial then watches, for ``watch_s`` after the kill:

* ``rejoined_s``: from the kill to the first Health report of a process of that name with a new
  pid (the router, which reports no Health: to its replacement's liveliness token seen on the
  bus);
* standing: every state seen keeps the base above ``min_height_fraction`` of the stand height
  and |roll|, |pitch| below ``max_tilt_deg`` (the e-stop eval's criterion). A killed sim takes
  its world with it: its trial is judged from the replacement's first state on;
* ``lost_stops``: how many controlled stops the plant made because its controllers fell silent
  or its router was gone (its ``controller_lost_stops`` and ``router_lost_stops`` gauges), and
  whether it was back under them at the end.

Last, ``up`` itself gets SIGKILL: ``left_after_s`` is how long until no process of the stack
remains (the services watch their parent).
"""

from __future__ import annotations

import math
import os
import signal
import threading
import time
from collections.abc import Callable, Sequence

import msgspec

from shared.config.robot import load_robot_params
from shared.messages import Health, RobotState
from shared.topics import HEALTH, STATE_MPC
from thrustwalk.benchmarks.procstat import all_stats, children, cmdline, read_stat
from thrustwalk.experiments.live_stack import LiveStack, process_name

#: The order of the kills: the controllers first, the plant and the router last.
TARGETS = ("gait", "mpc", "crd", "recorder", "dashboard", "router", "sim")


class KillProtocol(msgspec.Struct, frozen=True, kw_only=True):
    """What runs, what is killed, how long each trial watches, and the standing criterion."""

    overrides: tuple[str, ...] = ("scenario=scenarios/stand.yaml", "mpc.mode=crd")
    targets: tuple[str, ...] = TARGETS
    settle_s: float = 3.0
    watch_s: float = 8.0
    min_height_fraction: float = 0.7
    max_tilt_deg: float = 20.0


class KillTrial(msgspec.Struct, frozen=True, kw_only=True):
    """One SIGKILL and what followed it."""

    target: str
    old_pid: int
    new_pid: int | None
    rejoined_s: float | None
    states: int  # judged
    min_height_m: float
    max_tilt_deg: float
    standing: bool
    lost_stops: int
    sim_status: str  # the plant's last Health status and detail
    ok: bool


class KillResult(msgspec.Struct, frozen=True, kw_only=True):
    """Every trial, and the SIGKILL of ``up``."""

    protocol: KillProtocol
    stand_height_m: float
    trials: list[KillTrial]
    up_left_after_s: float | None  # None: something was still running after 30 s


class _Watch:
    """States and Health from the bus, from :meth:`begin` on (thread-safe)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self.states: list[tuple[float, RobotState]] = []
        self.health: list[tuple[float, Health]] = []
        self.last: dict[str, Health] = {}

    def on_state(self, s: RobotState) -> None:
        with self._lock:
            self.states.append((time.monotonic(), s))

    def on_health(self, h: Health) -> None:
        with self._lock:
            self.health.append((time.monotonic(), h))
            self.last[h.service] = h

    def begin(self) -> None:
        with self._lock:
            self.states.clear()
            self.health.clear()

    def snapshot(self) -> tuple[list[tuple[float, RobotState]], list[tuple[float, Health]]]:
        with self._lock:
            return list(self.states), list(self.health)


def current_pids(up_pid: int) -> dict[str, int]:
    """Process name -> pid of ``up``'s children now (restarted ones included)."""
    stats = all_stats()
    out: dict[str, int] = {}
    for child in children(up_pid, stats):
        name = process_name(cmdline(child.pid))
        if name is not None:
            out[name] = child.pid
    return out


def rejoin_time(
    target: str, old_pid: int, killed_at: float, health: Sequence[tuple[float, Health]]
) -> tuple[float | None, int | None]:
    """(seconds from the kill to the replacement's first Health, its pid); (None, None)."""
    for t, h in health:
        if t >= killed_at and h.service == target and h.pid != old_pid:
            return t - killed_at, h.pid
    return None, None


def _router_back(stack: LiveStack, old_pid: int, killed_at: float, watch_s: float) -> float | None:
    """Seconds from the kill until a new router process holds its liveliness token."""
    assert stack.up_pid is not None and stack.bus is not None
    while time.monotonic() - killed_at < watch_s:
        pid = current_pids(stack.up_pid).get("router")
        if pid not in (None, old_pid) and "router" in stack.bus.alive_services(timeout_s=0.2):
            return time.monotonic() - killed_at
        time.sleep(0.05)
    return None


def judge_states(
    states: Sequence[RobotState], stand_height_m: float, protocol: KillProtocol
) -> tuple[float, float, bool]:
    """(min base height [m], max |roll| or |pitch| [deg], standing) over ``states``."""
    if not states:
        return 0.0, 0.0, False
    min_h = min(s.base_pos_m[2] for s in states)
    tilt = max(max(abs(s.base_rpy_rad[0]), abs(s.base_rpy_rad[1])) for s in states)
    tilt_deg = math.degrees(tilt)
    standing = (
        min_h > protocol.min_height_fraction * stand_height_m and tilt_deg < protocol.max_tilt_deg
    )
    return round(min_h, 4), round(tilt_deg, 2), standing


def _lost_stops(before: Health | None, health: Sequence[tuple[float, Health]], plant: str) -> int:
    """How much the plant's ``controller_lost_stops`` and ``router_lost_stops`` grew from
    ``before`` over ``health`` (a restarted plant counts from 0 again)."""
    grown = 0
    for key in ("controller_lost_stops", "router_lost_stops"):
        counts = [h.extra.get(key, 0.0) for _, h in health if h.service == plant]
        if counts:
            base = before.extra.get(key, 0.0) if before is not None else 0.0
            grown += int(max(counts) - min(base, *counts))
    return grown


def run_trial(
    stack: LiveStack, watch: _Watch, target: str, protocol: KillProtocol, stand_height_m: float
) -> KillTrial:
    """SIGKILL ``target`` and watch ``protocol.watch_s``."""
    assert stack.up_pid is not None
    plant = stack.cfg.plant
    time.sleep(protocol.settle_s)
    old = current_pids(stack.up_pid).get(target)
    if old is None:
        raise RuntimeError(f"no {target} process under up (pids: {current_pids(stack.up_pid)})")
    watch.begin()
    before = watch.last.get(plant)
    killed_at = time.monotonic()
    os.kill(old, signal.SIGKILL)
    router_s = _router_back(stack, old, killed_at, protocol.watch_s) if target == "router" else None
    time.sleep(max(0.0, protocol.watch_s - (time.monotonic() - killed_at)))
    states, health = watch.snapshot()
    if target == "router":
        rejoined, new = router_s, current_pids(stack.up_pid).get("router")
    else:
        rejoined, new = rejoin_time(target, old, killed_at, health)
    if target == plant:  # the new world: judged from the replacement's states on
        states = [(t, s) for t, s in states if rejoined is not None and t >= killed_at + rejoined]
    min_h, tilt, standing = judge_states([s for _, s in states], stand_height_m, protocol)
    last = watch.last.get(plant)
    sim_status = "" if last is None else last.status + (f": {last.detail}" if last.detail else "")
    back = last is not None and not last.extra.get("estop_engaged", 1.0)
    return KillTrial(
        target=target,
        old_pid=old,
        new_pid=new,
        rejoined_s=None if rejoined is None else round(rejoined, 3),
        states=len(states),
        min_height_m=min_h,
        max_tilt_deg=tilt,
        standing=standing,
        lost_stops=_lost_stops(before, health, plant),
        sim_status=sim_status,
        ok=rejoined is not None and standing and back,
    )


def kill_up(stack: LiveStack, timeout_s: float = 30.0) -> float | None:
    """SIGKILL ``up`` alone; seconds until no process of the stack is left (None: timeout)."""
    assert stack.up_pid is not None
    pids = set(current_pids(stack.up_pid).values())
    os.kill(stack.up_pid, signal.SIGKILL)
    start = time.monotonic()
    while time.monotonic() - start < timeout_s:
        alive = {p for p in pids if (s := read_stat(p)) is not None and s.state != "Z"}
        if not alive:
            return round(time.monotonic() - start, 3)
        time.sleep(0.05)
    return None


def run_kill(
    protocol: KillProtocol, on_trial: Callable[[KillTrial], None] = lambda _t: None
) -> KillResult:
    """Start the stack, kill each target in turn, then kill ``up``."""
    trials: list[KillTrial] = []
    with LiveStack(protocol.overrides, robot="kill") as stack:
        assert stack.bus is not None
        stand_h = load_robot_params(stack.cfg.path(stack.cfg.robot_model)).stand.base_height_m
        watch = _Watch()
        stack.bus.subscribe(STATE_MPC, watch.on_state)
        stack.bus.subscribe(HEALTH, watch.on_health, service="*")
        for target in protocol.targets:
            trial = run_trial(stack, watch, target, protocol, stand_h)
            trials.append(trial)
            on_trial(trial)
        time.sleep(protocol.settle_s)
        left = kill_up(stack)
    return KillResult(
        protocol=protocol, stand_height_m=stand_h, trials=trials, up_left_after_s=left
    )


def table_lines(result: KillResult) -> list[str]:
    """A table, one line per trial, and the summary."""
    p = result.protocol
    lines = [
        f"{'target':<10} {'rejoin_s':>8} {'min_h_m':>7} {'tilt°':>6} {'stand':>5} "
        f"{'stops':>5}  plant at the end"
    ]
    for t in result.trials:
        rejoin = "-" if t.rejoined_s is None else f"{t.rejoined_s:.2f}"
        lines.append(
            f"{t.target:<10} {rejoin:>8} {t.min_height_m:>7.3f} {t.max_tilt_deg:>6.1f} "
            f"{'yes' if t.standing else 'NO':>5} {t.lost_stops:>5}  {t.sim_status}"
        )
    ok = sum(t.ok for t in result.trials)
    worst = max((t.rejoined_s or math.inf for t in result.trials), default=0.0)
    left = (
        "still running after 30 s"
        if result.up_left_after_s is None
        else (f"none left after {result.up_left_after_s:.2f} s")
    )
    lines.append(
        f"{ok} of {len(result.trials)} rejoined with the robot standing (base > "
        f"{p.min_height_fraction} x {result.stand_height_m:.2f} m, tilt < {p.max_tilt_deg:g}°); "
        f"slowest rejoin {worst:.2f} s; SIGKILL of up: {left}"
    )
    return lines
