"""``thrustwalk up``: the router and every service of the stack as processes, until Ctrl-C."""

from __future__ import annotations

import argparse
import logging
import os
import signal
import threading
import time
from typing import Any

from shared.args import add_config_args, config_args, load_from_args, setup_logging
from shared.bus import Bus
from shared.config import ConfigError, StackConfig
from shared.config.zenoh_auth import CredentialsError
from shared.launcher import ProcessGroup, wait_for_tcp
from shared.messages import Health
from shared.parent import watch_parent
from shared.runtime import HEALTH_PERIOD_S
from shared.topics import HEALTH
from thrustwalk.supervisor import RestartPolicy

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


def supervise(
    group: ProcessGroup, cfg: StackConfig, argv: list[str], bus: Bus, stop: threading.Event
) -> bool:
    """Until ``stop``: restart exited processes by the policy, publish ``health/up`` at 2 Hz.

    True when every process is still up (or restarting) at the end.
    """
    policy = RestartPolicy(cfg.supervisor)
    handled: set[int] = set()  # PIDs whose exit was seen
    health = bus.publisher(HEALTH, service="up")
    t0 = next_health = time.monotonic()
    while not stop.wait(0.1):
        now = time.monotonic()
        for name, child in list(group.children.items()):
            code = child.proc.poll()
            if code is None or child.proc.pid in handled:
                continue
            handled.add(child.proc.pid)
            at = policy.on_exit(name, code, now)
            if at is None:
                log.error("%s exited with code %s; not restarting it", name, code)
            else:
                log.error("%s exited with code %s; restarting in %.1f s", name, code, at - now)
        for name in policy.due(now):
            log.info("restarting %s", name)
            group.start_service(name, argv)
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
    if cfg.zenoh.auth:
        try:
            cfg.zenoh.load_credentials()
        except CredentialsError as err:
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
        with Bus.open(cfg.zenoh, cfg.robot) as bus:
            missing = bus.wait_alive(
                set(cfg.processes), args.alive_timeout, abort=lambda: bool(group.exited())
            )
            if missing:
                log.error(
                    "not alive after %.0f s: %s", args.alive_timeout, ", ".join(sorted(missing))
                )
            else:
                log.info("all alive: %s", ", ".join(cfg.processes))
                if "dashboard" in cfg.processes:
                    d = cfg.dashboard
                    log.info("dashboard at http://%s:%d", d.host, d.port)
                if "rerun" in cfg.processes:
                    d = cfg.dashboard
                    log.info("rerun viewer at http://%s:%d", d.host, d.rerun_web_port)
            if not supervise(group, cfg, config_args(args), bus, stop):
                code = 1
    except TimeoutError as err:
        log.error("%s", err)
        code = 1
    finally:
        log.info("stopping")
        group.stop()
    return code
