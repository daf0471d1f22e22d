"""``thrustwalk up``: the router and every service of the stack as processes, until Ctrl-C."""

from __future__ import annotations

import argparse
import logging
import signal
import threading
from typing import Any

from shared.args import add_config_args, config_args, load_from_args, setup_logging
from shared.bus import Bus
from shared.config import ConfigError, StackConfig
from shared.launcher import ProcessGroup, wait_for_tcp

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
    stop = threading.Event()

    def on_signal(_signum: int, _frame: Any) -> None:
        stop.set()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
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
            reported: set[str] = set()
            while not stop.wait(0.2):
                for name, rc in group.exited():
                    if name not in reported:
                        reported.add(name)
                        log.error("%s exited with code %s", name, rc)
                        code = 1
                if "router" in reported:
                    break
    except TimeoutError as err:
        log.error("%s", err)
        code = 1
    finally:
        log.info("stopping")
        group.stop()
    return code
