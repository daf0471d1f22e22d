"""A service stops when the process that started it is gone, so a killed launcher leaves no orphans.

The launcher (:class:`shared.launcher.ProcessGroup`) puts its own PID in ``THRUSTWALK_PARENT_PID``
for every child; a service watches its parent PID and sets its stop event when the parent
changes (the kernel re-parents an orphan to init or a subreaper). Polling rather than
``PR_SET_PDEATHSIG``: the signal fires when the *thread* that forked exits, which is not the
same as the launcher exiting. A process started by hand (or by a container engine) has no such
variable and is not watched.
"""

from __future__ import annotations

import logging
import os
import threading

PARENT_ENV = "THRUSTWALK_PARENT_PID"
log = logging.getLogger(__name__)


def expected_parent() -> int | None:
    """The launcher's PID this process was started with, or None when it was started by hand."""
    text = os.environ.get(PARENT_ENV, "")
    return int(text) if text.isdigit() and int(text) > 1 else None


def watch_parent(stop: threading.Event, period_s: float = 0.5) -> threading.Thread | None:
    """Set ``stop`` once the launcher is gone; a daemon thread, None when there is no launcher."""
    parent = expected_parent()
    if parent is None:
        return None
    if os.getppid() != parent:  # the launcher died before this process got here
        log.warning("launcher %d is gone; stopping", parent)
        stop.set()
        return None

    def watch() -> None:
        while not stop.wait(period_s):
            if os.getppid() != parent:
                log.warning("launcher %d is gone; stopping", parent)
                stop.set()
                return

    thread = threading.Thread(target=watch, name="parent-watch", daemon=True)
    thread.start()
    return thread
