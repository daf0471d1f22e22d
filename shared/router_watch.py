"""Whether this process still reaches a Zenoh router, as the plant needs to know.

Operators reach the robot through the router (``thrustwalk estop``, ``push`` and a remote
dashboard are its clients), so a plant that has lost its router can no longer be e-stopped. The
plant takes that as a reason for the controlled stop (``CommandInbox.on_router``), as a wireless
e-stop stops a machine whose heartbeat is gone. Peers keep their direct links without the
router, so the controllers may well go on commanding; that is not enough.

``RouterWatch`` polls the session's connected routers (``session.info.routers_zid()``, about a
microsecond; a link's loss shows within ~50 ms) on its own thread and calls ``on_change(False)``
once none has been connected for ``lost_s`` of wall time, ``on_change(True)`` once one is back.
``warn_without_router`` says once, for any service, that it has not reached a router since it
started: a peer opens its session without one and would otherwise wait in silence.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from typing import Any

POLL_S = 0.05
log = logging.getLogger(__name__)


class RouterWatch:
    """Report losing (after ``lost_s``) and regaining a router of ``session``."""

    def __init__(
        self,
        session: Any,
        lost_s: float,
        on_change: Callable[[bool], None],
        stop: threading.Event,
    ) -> None:
        self._session, self._lost_s, self._on_change, self._stop = session, lost_s, on_change, stop
        self.connected = True  # as last reported
        self._thread = threading.Thread(target=self._loop, name="router-watch", daemon=True)

    def start(self) -> None:
        """Start watching (off when ``lost_s`` is 0)."""
        if self._lost_s > 0:
            self._thread.start()

    def _loop(self) -> None:
        last_seen = time.monotonic()
        while not self._stop.wait(POLL_S):
            now = time.monotonic()
            if has_router(self._session):
                last_seen = now
                if not self.connected:
                    self.connected = True
                    self._on_change(True)
            elif self.connected and now - last_seen >= self._lost_s:
                self.connected = False
                self._on_change(False)


def has_router(session: Any) -> bool:
    """Whether ``session`` is connected to a router (True while it closes: nothing to tell)."""
    try:
        return bool(session.info.routers_zid())
    except Exception:  # the session is closing
        return True


def plant_router_watch(
    session: Any,
    lost_s: float,
    on_router: Callable[[bool], None],
    lock: Any,
    stop: threading.Event,
) -> RouterWatch:
    """The plant's watch: ``on_router`` (its inbox's) called under ``lock`` on each change,
    which is logged."""

    def on_change(connected: bool) -> None:
        with lock:
            on_router(connected)
        log.warning(
            "router %s", "back" if connected else "lost: the controlled stop until it is back"
        )

    return RouterWatch(session, lost_s, on_change, stop)


def warn_without_router(session: Any, within_s: float, why: str, stop: threading.Event) -> None:
    """Log ``why`` once, as a warning, if ``session`` reaches no router within ``within_s`` of
    now (on its own thread; nothing when ``stop`` is set first)."""

    def check() -> None:
        deadline = time.monotonic() + within_s
        while not stop.wait(POLL_S):
            if has_router(session):
                return
            if time.monotonic() >= deadline:
                log.warning("%s", why)
                return

    threading.Thread(target=check, name="router-join", daemon=True).start()
