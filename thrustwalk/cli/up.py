"""``thrustwalk up``: the router and every service of the stack as processes, until Ctrl-C."""

from __future__ import annotations

import argparse
import contextlib
import logging
import os
import signal
import threading
import time
from typing import Any

from shared.args import add_config_args, config_args, load_from_args, setup_logging
from shared.bus import Bus
from shared.config import ConfigError, StackConfig
from shared.config.zenoh import ONE_PROCESS_ZID
from shared.config.zenoh_auth import CredentialsError
from shared.launcher import ProcessGroup, wait_for_tcp
from shared.messages import Health
from shared.parent import watch_parent
from shared.runtime import HEALTH_PERIOD_S
from shared.topics import HEALTH
from thrustwalk.supervisor import RestartPolicy, Watchdog

log = logging.getLogger("up")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``up`` takes the shared config arguments, a clock choice and an alive timeout."""
    add_config_args(parser)
    parser.add_argument(
        "--lockstep", action="store_true", help="lockstep clock instead of realtime (the default)"
    )
    parser.add_argument("--no-router", action="store_true", help="join an already running router")
    parser.add_argument(
        "--rerun", action="store_true", help="also stream to a rerun web viewer on loopback"
    )
    parser.add_argument("--alive-timeout", type=float, default=90.0, help="seconds to come up")


def start_stack(
    group: ProcessGroup, cfg: StackConfig, argv: list[str], router: bool = True
) -> None:
    """Start the router (unless ``router`` is False), wait for it, then start every process."""
    if router:
        group.start_service("router", argv)
        wait_for_tcp(cfg.zenoh.router_endpoint, timeout_s=30.0)
    for name in cfg.processes:
        group.start_service(name, argv)


_KILL_GRACE_S = 2.0  # [s] between SIGABRT (a hung process prints its stacks) and SIGKILL


def supervise(
    group: ProcessGroup,
    cfg: StackConfig,
    argv: list[str],
    bus: Bus,
    stop: threading.Event,
    *,
    alive_timeout_s: float,
) -> bool:
    """Until ``stop``: restart exited processes by the policy, kill hung ones (their exit then
    restarts them), publish ``health/up`` at 2 Hz; log once when every process reports.

    True when every process is still up (or restarting) at the end.
    """
    policy, watchdog = RestartPolicy(cfg.supervisor), Watchdog(cfg.supervisor)
    t0 = next_health = time.monotonic()
    watched = set(cfg.processes)  # the services; the router reports no Health
    for name, child in group.children.items():
        if name in watched:
            watchdog.started(name, child.proc.pid, t0)
    bus.subscribe(HEALTH, lambda h: watchdog.reported(h.pid, time.monotonic()), service="*")
    handled: set[int] = set()  # PIDs whose exit was seen
    killing: dict[int, float] = {}  # PID -> when it was sent SIGABRT
    health = bus.publisher(HEALTH, service="up")
    waiting = set(watched)
    while not stop.wait(0.1):
        now = time.monotonic()
        if waiting:
            waiting -= watchdog.reporting()
            if not waiting:
                log.info("all alive: %s", ", ".join(cfg.processes))
                _log_addresses(cfg)
            elif now - t0 > alive_timeout_s:
                log.error("not alive after %.0f s: %s", alive_timeout_s, ", ".join(sorted(waiting)))
                waiting = set()
        for name, pid, why in watchdog.hung(now):
            log.error("%s (pid %d) hung: %s; killing it", name, pid, why)
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGABRT)  # PYTHONFAULTHANDLER: its threads' stacks first
            killing[pid] = now
        for pid, since in list(killing.items()):
            if now - since > _KILL_GRACE_S:
                with contextlib.suppress(ProcessLookupError):
                    os.kill(pid, signal.SIGKILL)
                del killing[pid]
        for name, child in list(group.children.items()):
            code = child.proc.poll()
            if code is None or child.proc.pid in handled:
                continue
            handled.add(child.proc.pid)
            watchdog.exited(child.proc.pid)
            killing.pop(child.proc.pid, None)
            at = policy.on_exit(name, code, now)
            if at is None:
                log.error("%s exited with code %s; not restarting it", name, code)
            else:
                log.error("%s exited with code %s; restarting in %.1f s", name, code, at - now)
        for name in policy.due(now):
            log.info("restarting %s", name)
            pid = group.start_service(name, argv).proc.pid
            if name in watched:
                watchdog.started(name, pid, now)
        if now >= next_health:
            next_health = now + HEALTH_PERIOD_S
            status, detail = policy.health(now)
            health.put(
                Health(
                    service="up",
                    pid=os.getpid(),
                    uptime_s=now - t0,
                    loop_hz=0.0,
                    handler_us_p50=0.0,
                    handler_us_p99=0.0,
                    handled=0,
                    drops={},
                    status=status,
                    detail=detail,
                    extra={f"restarts.{n}": float(c) for n, c in policy.restarts().items()},
                )
            )
    return policy.health(time.monotonic())[0] != "fault"


def _log_addresses(cfg: StackConfig) -> None:
    d = cfg.dashboard
    if "dashboard" in cfg.processes:
        log.info("dashboard at http://%s:%d", d.host, d.port)
    if "rerun" in cfg.processes:
        log.info("rerun viewer at http://%s:%d", d.host, d.rerun_web_port)


def run(args: argparse.Namespace) -> int:
    """Bring the stack up, report, and stop everything on SIGINT/SIGTERM."""
    setup_logging(args.log_level, "up")
    if not args.lockstep:
        args.overrides = ["lockstep.enabled=false", *args.overrides]
    try:
        cfg = load_from_args(args)
        if args.rerun and "rerun" not in cfg.services:
            args.overrides = [*args.overrides, f"services=[{','.join((*cfg.services, 'rerun'))}]"]
            cfg = load_from_args(args)
    except ConfigError as err:
        log.error("%s", err)
        return 2
    if cfg.zenoh.zid:
        log.error("%s", ONE_PROCESS_ZID)
        return 2
    try:
        for zenoh_cfg in {cfg.zenoh, *(cfg.zenoh.for_process(p) for p in cfg.processes)}:
            zenoh_cfg.check_credentials()
    except CredentialsError as err:  # before the session, so it is one line, not a trace
        log.error("%s", err)
        return 2
    stop = threading.Event()

    def on_signal(_signum: int, _frame: Any) -> None:
        stop.set()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    watch_parent(stop)  # started by a tool (a bench, an eval) that is gone: stop the stack
    group = ProcessGroup()
    code = 0
    try:
        start_stack(group, cfg, config_args(args), router=not args.no_router)
        # A client of the router: the Health that supervision acts on comes from nodes
        # the router has checked the role of, never over a link this process dialed.
        with Bus.open(cfg.zenoh.as_client(), cfg.robot) as bus:
            bus.declare_alive("up")  # status lists it alive beside the Health it publishes
            if not supervise(
                group, cfg, config_args(args), bus, stop, alive_timeout_s=args.alive_timeout
            ):
                code = 1
    except TimeoutError as err:
        log.error("%s", err)
        code = 1
    finally:
        log.info("stopping")
        group.stop()
    return code
