"""The one way a service runs: config, bus, liveliness, Health at 2 Hz, clean stop.

A service is a class built from a ``ServiceContext`` (everything injected). Callback-driven
services just register handlers in ``__init__``; a service with its own loop (the plant)
overrides ``run``. ``service_main`` does the rest: SIGINT/SIGTERM set ``ctx.stop``; once built,
the service's threads get their scheduling (``shared.scheduling``); the Zenoh session is always
released; an exception from ``run`` is logged, reported in Health as a fault,
and gives exit code 1.
"""

from __future__ import annotations

import argparse
import logging
import os
import signal
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any, Literal

from shared.args import add_config_args, load_from_args, setup_logging
from shared.bus import Bus
from shared.config import ConfigError, StackConfig
from shared.config.zenoh import ZenohConfig
from shared.config.zenoh_auth import CredentialsError
from shared.messages import Health
from shared.parent import watch_parent
from shared.router_watch import warn_without_router
from shared.scheduling import schedule_service
from shared.stats import HandlerStats
from shared.topics import HEALTH

log = logging.getLogger(__name__)
HEALTH_PERIOD_S = 0.5
JOIN_WARN_S = 5.0  # a service that has reached no router this long after its start says so


@dataclass
class ServiceContext:
    """What a service is given: its name, config, bus, and the runtime's shared state."""

    name: str
    cfg: StackConfig
    bus: Bus
    stats: HandlerStats = field(default_factory=HandlerStats)
    lock: threading.RLock = field(default_factory=threading.RLock)
    stop: threading.Event = field(default_factory=threading.Event)

    @contextmanager
    def handling(self) -> Iterator[None]:
        """Time one handled message into the Health statistics."""
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.stats.record(time.perf_counter() - t0)


class ServiceBase:
    """Default behaviour: wait for stop, no extra gauges, nothing to close."""

    def __init__(self, ctx: ServiceContext) -> None:
        self.ctx = ctx

    def run(self) -> None:
        """Block until the service should stop (override for services with their own loop)."""
        self.ctx.stop.wait()

    def health_extra(self) -> dict[str, float]:
        """Service-specific gauges for Health."""
        return {}

    def health_status(self) -> tuple[Literal["ok", "degraded", "fault"], str]:
        """Status and detail for Health."""
        return "ok", ""

    def close(self) -> None:
        """Release what the service holds (the bus is closed by the runtime)."""


class HealthReporter:
    """Publishes a service's Health on start and then every ``HEALTH_PERIOD_S``, on its own
    thread (the first report at once: a restarted process counts as back from it)."""

    def __init__(self, ctx: ServiceContext, service: ServiceBase) -> None:
        self._ctx = ctx
        self._service = service
        self._pub = ctx.bus.publisher(HEALTH, service=ctx.name)
        self._t0 = time.monotonic()
        self._last = (self._t0, 0)
        self._done = threading.Event()
        self.fault = ""
        self._thread = threading.Thread(target=self._loop, name="health", daemon=True)

    def start(self) -> None:
        """Start publishing."""
        self._thread.start()

    def snapshot(self) -> Health:
        """The Health message as of now."""
        now = time.monotonic()
        handled, p50, p99 = self._ctx.stats.summary()
        last_t, last_n = self._last
        self._last = (now, handled)
        status, detail = self._service.health_status()
        if self.fault:
            status, detail = "fault", self.fault
        return Health(
            service=self._ctx.name,
            pid=os.getpid(),
            uptime_s=now - self._t0,
            loop_hz=(handled - last_n) / max(now - last_t, 1e-9),
            handler_us_p50=p50,
            handler_us_p99=p99,
            handled=handled,
            drops=self._ctx.bus.drops.snapshot(),
            status=status,
            detail=detail,
            extra=self._service.health_extra(),
        )

    def publish_now(self) -> None:
        """Publish one Health immediately (e.g. the final fault)."""
        try:
            self._pub.put(self.snapshot())
        except Exception:
            log.exception("health publish failed")

    def _loop(self) -> None:
        self.publish_now()
        while not self._done.wait(HEALTH_PERIOD_S):
            self.publish_now()

    def stop(self) -> None:
        """Stop publishing."""
        self._done.set()
        self._thread.join(timeout=2.0)


def service_main(
    name: str,
    build: Callable[[ServiceContext], ServiceBase],
    argv: list[str] | None = None,
) -> int:
    """Parse config arguments, open the bus, build and run the service, stop cleanly."""
    parser = argparse.ArgumentParser(prog=f"thrustwalk-{name}")
    add_config_args(parser)
    args = parser.parse_args(argv)
    setup_logging(args.log_level, name)
    try:
        cfg = load_from_args(args)
    except ConfigError as err:
        log.error("%s", err)
        return 2
    return run_service(name, cfg, build)


def _no_router(name: str, cfg: ZenohConfig) -> str:
    """Why a service may have reached no router, for the log."""
    why = (
        f"no Zenoh router at {cfg.router_endpoint} accepted this process yet: is it running, "
        "and does it know this process's user (a router started before the credentials file "
        "changed refuses the new ones)?"
    )
    if cfg.zid:
        why += (
            f" If it is, another process may hold this one's Zenoh id ({cfg.zid}, the stack's "
            f"{name}): a second {name} on one stack runs with --set zenoh.mode=client"
        )
    return why


def run_service(name: str, cfg: StackConfig, build: Callable[[ServiceContext], ServiceBase]) -> int:
    """Run one service with a loaded config until SIGINT/SIGTERM or until ``run`` returns."""
    stop = threading.Event()

    def on_signal(signum: int, _frame: Any) -> None:
        log.info("received %s, stopping", signal.Signals(signum).name)
        stop.set()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    watch_parent(stop)
    zenoh_cfg = cfg.zenoh.for_process(name)
    try:
        zenoh_cfg.check_credentials()
    except CredentialsError as err:  # before the session, so it is one line, not a trace
        log.error("%s", err)
        return 2
    with Bus.open(zenoh_cfg, cfg.robot) as bus:
        warn_without_router(bus.session, JOIN_WARN_S, _no_router(name, zenoh_cfg), stop)
        ctx = ServiceContext(name=name, cfg=cfg, bus=bus, stop=stop)
        try:
            service = build(ctx)
        except Exception as err:
            log.error("startup failed: %s", err)
            return 1
        schedule_service(name, cfg)
        reporter = HealthReporter(ctx, service)
        reporter.start()
        bus.declare_alive(name)
        log.info("up (robot %s)", cfg.robot)
        code = 0
        try:
            service.run()
        except Exception as err:
            log.exception("stopped by an error")
            reporter.fault = str(err)
            reporter.publish_now()
            code = 1
        finally:
            stop.set()
            reporter.stop()
            service.close()
        log.info("stopped")
        return code
