"""Where episodes run: the local spawn pool, or the workers of a Dask cluster.

Both are a ``concurrent.futures.Executor`` to the code that runs episodes (the eval runner,
``collect``): the local one is :func:`thrustwalk.worker_pool.spawn_pool`, the cluster one is a
``dask.distributed`` client's executor. :func:`as_done` is the one loop over them: it submits
one call per key and yields each key once, when its call is done.

On a cluster each call is one task with a deterministic key (``pure=True``: the hash of the
function and its arguments), so a task is identified by its episode's spec. When a worker dies
while it runs a task, the scheduler runs the task again on another worker and the client still
gets ONE result for it; after more than ``distributed.scheduler.allowed-failures`` (3) deaths
the task fails with ``KilledWorker``, which the caller reports as that episode's failure. Episode
functions return everything they produce (collect returns the recording's bytes), so a rerun
leaves nothing behind on the worker that died, and the client writes each result once.

Before the first task, every worker connected at that moment is checked against this
checkout (:func:`worker_facts`): a worker without the configs directory or on other code is
refused, a worker on another CPU or with other package versions gets a warning (its numbers
may differ in the last bits; docs/results/README.md, "Reproducibility").
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable, Iterator, Mapping
from concurrent import futures
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

from thrustwalk.worker_pool import spawn_pool

T = TypeVar("T")

#: The environment variable that names a scheduler when ``--scheduler`` is not given.
SCHEDULER_ENV = "THRUSTWALK_SCHEDULER"
#: How long to wait for the scheduler to answer, and for a first worker to join [s].
CONNECT_TIMEOUT_S = 30.0
WORKER_TIMEOUT_S = 120.0


class ClusterError(RuntimeError):
    """The cluster cannot run this checkout's episodes; the message says which worker and why."""


@dataclass(frozen=True)
class Workers:
    """An executor that runs episodes, a description of it for the summary line, and the
    errors by which its futures say that a task was lost (not failed by its own code)."""

    executor: futures.Executor
    description: str
    lost: tuple[type[Exception], ...] = ()


def scheduler_address(given: str | None) -> str | None:
    """``--scheduler`` if given, else ``$THRUSTWALK_SCHEDULER``, else None (the local pool)."""
    return given or os.environ.get(SCHEDULER_ENV) or None


def add_scheduler_argument(parser: argparse.ArgumentParser) -> None:
    """``--scheduler tcp://HOST:8786`` on an ``argparse`` parser."""
    parser.add_argument(
        "--scheduler",
        default=None,
        metavar="tcp://HOST:8786",
        help="run each episode as a task on this Dask scheduler's workers instead of in --jobs "
        f"local worker processes (default: ${SCHEDULER_ENV}; neither: local)",
    )


@contextmanager
def episode_workers(n_jobs: int, scheduler: str | None, configs_dir: Path) -> Iterator[Workers]:
    """Local spawned worker processes (``n_jobs``), or the workers of ``scheduler`` (checked
    to run this checkout with ``configs_dir``)."""
    if scheduler is None:
        n = max(n_jobs, 1)
        with spawn_pool(n) as pool:
            yield Workers(pool, f"{n} local worker process{'es' if n > 1 else ''}")
        return
    from distributed import Client, KilledWorker  # noqa: PLC0415 (only a cluster run needs it)

    # distributed's Client has no annotations (hence the ignores); its executor is a
    # concurrent.futures.Executor.
    try:
        client = Client(scheduler, timeout=CONNECT_TIMEOUT_S, set_as_default=False)  # type: ignore[no-untyped-call]
    except OSError as err:
        raise ClusterError(f"cannot reach the scheduler {scheduler}: {err}") from err
    try:
        n_workers = check_workers(client, configs_dir)
        executor: futures.Executor = client.get_executor(pure=True)  # type: ignore[no-untyped-call]
        try:
            yield Workers(executor, f"{n_workers} workers of {scheduler}", (KilledWorker,))
        finally:
            executor.shutdown(wait=False)  # cancels what is still queued or running
    finally:
        client.close()  # type: ignore[no-untyped-call]


@contextmanager
def as_done(
    executor: futures.Executor, fn: Callable[..., T], calls: Mapping[str, tuple[Any, ...]]
) -> Iterator[Iterator[tuple[str, futures.Future[T]]]]:
    """Submit ``fn(*args)`` for every key of ``calls``; iterate over each key once with its
    finished future, in the order they finish. Leaving the block early (an error, Ctrl-C)
    cancels the calls not yet started."""
    pending = {executor.submit(fn, *args): key for key, args in calls.items()}
    try:
        yield ((pending[fut], fut) for fut in futures.as_completed(pending))
    finally:
        for fut in pending:
            fut.cancel()


#: Facts of ``versions()`` that do not change numbers (or that code_version covers).
_NOT_COMPARED = ("platform", "cpus", "thrustwalk_commit")


def worker_facts(configs_dir: str) -> dict[str, Any]:
    """What a worker runs (called ON the worker): code version, CPU, versions, configs."""
    from thrustwalk.experiments.results import versions  # noqa: PLC0415
    from thrustwalk.provenance import code_version  # noqa: PLC0415

    return {
        "code_version": code_version(),
        "versions": {k: v for k, v in versions().items() if k not in _NOT_COMPARED},
        "configs_dir": Path(configs_dir).is_dir(),
        "pid": os.getpid(),
    }


def check_workers(client: Any, configs_dir: Path) -> int:
    """Refuse workers that cannot run this checkout's episodes, warn about those whose numbers
    may differ; the number of workers (waits up to WORKER_TIMEOUT_S for the first)."""
    configs = str(configs_dir.resolve())
    if not client.scheduler_info()["workers"]:
        print(f"cluster: waiting for a worker to join {client.scheduler.address}", file=sys.stderr)
        client.wait_for_workers(1, timeout=WORKER_TIMEOUT_S)
    info = client.scheduler_info()["workers"]
    here = worker_facts(configs)
    facts: dict[str, dict[str, Any]] = client.run(worker_facts, configs)
    problems = []
    for addr, f in sorted(facts.items()):
        if not f["configs_dir"]:
            problems.append(f"{addr} has no {configs} (workers need this checkout at this path)")
        if f["code_version"] != here["code_version"]:
            problems.append(
                f"{addr} runs code {f['code_version']}, this checkout is {here['code_version']}"
            )
        other = {k: v for k, v in f["versions"].items() if here["versions"].get(k) != v}
        if other:
            print(f"cluster: warning: {addr} differs in {other}: numbers may move", file=sys.stderr)
        if info.get(addr, {}).get("nthreads", 1) > 1:
            print(
                f"cluster: warning: {addr} has {info[addr]['nthreads']} threads, so episodes "
                "share its process; start workers with --nthreads 1",
                file=sys.stderr,
            )
    if problems:
        raise ClusterError("; ".join(problems))
    return len(facts)
