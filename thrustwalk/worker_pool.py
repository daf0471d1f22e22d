"""A spawn process pool whose workers stop when their parent is gone.

``collect`` and the eval runner run one episode per worker (here, or on a Dask cluster's
workers: thrustwalk/cluster.py), and an episode starts its own service processes. When the parent is killed (SIGKILL, a closed terminal, a CI timeout) the
pool's workers are orphaned and would keep running episodes, and their stacks, to the end.
Each worker here watches its parent; once the parent is gone it raises ``SystemExit`` in its
main thread, so the episode's ``finally`` stops its services, and then the worker exits
(the pool machinery would catch the ``SystemExit`` as the job's result and wait for the next
job from a parent that is gone). SIGTERM to a worker does the same; its default action would
kill the worker without running ``finally``.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Callable
from concurrent import futures
from types import FrameType
from typing import ParamSpec, TypeVar

P = ParamSpec("P")
T = TypeVar("T")

#: How often a worker checks that its parent is alive.
PARENT_POLL_S = 0.5
#: A worker's exit status when its parent is gone or it was sent SIGTERM (128 + SIGTERM).
EXIT_CODE = 128 + signal.SIGTERM


_stopping = threading.Event()


def _exit(_signum: int, _frame: FrameType | None) -> None:
    _stopping.set()
    sys.exit(EXIT_CODE)


def _watch_parent(parent_pid: int) -> None:
    while os.getppid() == parent_pid:
        time.sleep(PARENT_POLL_S)
    # Delivered to this process, the handler runs in the main thread (the episode's).
    os.kill(os.getpid(), signal.SIGTERM)


def _init_worker(parent_pid: int) -> None:
    signal.signal(signal.SIGTERM, _exit)
    threading.Thread(target=_watch_parent, args=(parent_pid,), daemon=True).start()


def _call(fn: Callable[P, T], /, *args: P.args, **kwargs: P.kwargs) -> T:
    try:
        return fn(*args, **kwargs)
    finally:
        if _stopping.is_set():
            sys.stderr.flush()
            os._exit(EXIT_CODE)


class _ParentBoundPool(futures.ProcessPoolExecutor):
    def submit(self, fn: Callable[P, T], /, *args: P.args, **kwargs: P.kwargs) -> futures.Future[T]:
        return super().submit(_call, fn, *args, **kwargs)


def spawn_pool(max_workers: int) -> futures.ProcessPoolExecutor:
    """A ``ProcessPoolExecutor`` of at least one spawned worker that exits with its parent."""
    return _ParentBoundPool(
        max_workers=max(max_workers, 1),
        mp_context=multiprocessing.get_context("spawn"),
        initializer=_init_worker,
        initargs=(os.getpid(),),
    )
