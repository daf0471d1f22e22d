"""A small push sweep on a Dask cluster equals the local pool's, trial for trial; a worker killed
mid-episode has its episode rerun, and the sweep still gives every trial exactly once.

A ``LocalCluster`` of two spawned worker processes (one thread each, loopback only, no
dashboard) stands in for other machines: the client reaches it over TCP like any scheduler.
Episodes are short in-process ones (``--backend inproc``), with their traces, so the
comparison covers every state's roll, pitch and thrust, not only the metrics.
"""

from __future__ import annotations

import os
import signal
import threading
import time
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest
from distributed import Client, LocalCluster

from shared.config import CONFIGS_DIR
from shared.launcher import wait_until
from tests.integration.dask_cluster import connect, loopback_cluster, on_scheduler
from thrustwalk.cluster import episode_workers
from thrustwalk.experiments.grid import PushTrial
from thrustwalk.experiments.runner import Job, JobResult, run_jobs, run_on

pytestmark = [pytest.mark.integration, pytest.mark.slow]

#: Wall-clock fields of an episode's metrics: the only ones that may differ between two runs.
VOLATILE = {"wall_s", "total_wall_s", "rtf"}

TRIALS = [
    PushTrial("nominal", 20.0, "+y", 0, onset_s=0.6, duration_s=0.2, window_s=0.5),
    PushTrial("nominal", 30.0, "-x", 1, onset_s=0.7, duration_s=0.2, window_s=0.4),
    PushTrial("none", 25.0, "-y", 2, onset_s=0.655, duration_s=0.2, window_s=0.4),
    PushTrial("nominal", 35.0, "+x", 3, onset_s=0.5, duration_s=0.3, window_s=0.5),
]
JOBS = [Job(t.key, t.spec("push"), t.onset_s, keep_trace=True) for t in TRIALS]


def stable(r: JobResult) -> JobResult:
    """``r`` without its wall-clock fields."""
    return replace(r, metrics={k: v for k, v in r.metrics.items() if k not in VOLATILE})


@pytest.fixture(scope="module")
def local() -> list[JobResult]:
    """The sweep on the local spawn pool (two worker processes), as without --scheduler."""
    out = run_jobs(JOBS, backend="inproc", n_jobs=2, progress=False)
    assert all(r.error is None for r in out), [r.error for r in out]
    return out


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    stat = Path(f"/proc/{pid}/stat")  # a zombie answers signal 0; it has exited all the same
    return stat.is_file() and stat.read_text().rsplit(")", 1)[1].split()[0] != "Z"


@pytest.fixture
def cluster() -> Iterator[LocalCluster]:
    """Two worker processes on loopback; afterwards, every one of them is gone."""
    pids: set[int] = set()
    with loopback_cluster(2) as c, connect(c) as client:
        pids.update(client.run(os.getpid).values())
        yield c
        pids.update(client.run(os.getpid).values())
    assert wait_until(lambda: not any(_alive(p) for p in pids), 20.0), "a worker outlived it"


def test_a_cluster_sweep_equals_the_local_one_trial_for_trial(
    local: list[JobResult], cluster: LocalCluster
) -> None:
    remote = run_jobs(JOBS, backend="inproc", scheduler=cluster.scheduler_address, progress=False)
    assert [r.key for r in remote] == [j.key for j in JOBS]
    for a, b in zip(local, remote, strict=True):
        assert stable(a) == stable(b), a.key
        assert b.trace is not None and len(b.trace.roll_rad) == b.metrics["ticks"]


def _executing(dask_worker: Any) -> list[str]:
    return [str(ts.key) for ts in dask_worker.state.executing]


def _suspicious(dask_scheduler: Any, keys: list[str]) -> dict[str, int]:
    return {k: dask_scheduler.tasks[k].suspicious for k in keys if k in dask_scheduler.tasks}


def _kill(client: Client, addr: str, keys: list[str], killed: dict[str, Any]) -> None:
    pid = client.run(os.getpid, workers=[addr])[addr]
    os.kill(pid, signal.SIGKILL)
    killed.update(pid=pid, keys=keys)
    wait_until(lambda: addr not in client.scheduler_info()["workers"], 30.0)
    killed["suspicious"] = on_scheduler(client, _suspicious, keys=keys)


def _kill_one_mid_episode(address: str, killed: dict[str, Any]) -> None:
    """SIGKILL the process of a worker seen running the same episode at two looks 0.3 s apart
    (mid-episode, not at its start); note what it ran and how many worker deaths the scheduler
    counts against those tasks. A look that fails (a worker still starting does not answer the
    broadcast in time on a loaded machine) is retried."""
    with connect(address) as client:
        deadline = time.monotonic() + 90.0
        while time.monotonic() < deadline:
            try:
                running = {a: k for a, k in client.run(_executing).items() if k}
                if running:
                    time.sleep(0.3)
                    still = {a: k for a, k in client.run(_executing).items() if k}
                    victims = [a for a in still if set(still[a]) & set(running.get(a, []))]
                    if victims:
                        _kill(client, victims[0], still[victims[0]], killed)
                        return
            except (OSError, TimeoutError):
                pass
            time.sleep(0.05)


def test_a_worker_killed_mid_episode_has_its_episode_rerun_exactly_once(
    local: list[JobResult], cluster: LocalCluster
) -> None:
    killed: dict[str, Any] = {}
    killer = threading.Thread(
        target=_kill_one_mid_episode, args=(cluster.scheduler_address, killed), daemon=True
    )
    done: list[JobResult] = []
    with episode_workers(2, cluster.scheduler_address, CONFIGS_DIR) as workers:
        killer.start()
        remote = run_on(workers, JOBS, "inproc", on_done=done.append)
    killer.join(30.0)
    assert killed.get("keys"), "no worker was caught running an episode"
    assert not _alive(killed["pid"])
    # the scheduler counted the death against the episode it was running: it ran it again
    assert killed["suspicious"] and all(n == 1 for n in killed["suspicious"].values())
    assert sorted(r.key for r in done) == sorted(j.key for j in JOBS)  # each exactly once
    assert [r.key for r in remote] == [j.key for j in JOBS]
    for a, b in zip(local, remote, strict=True):
        assert b.error is None, b.error
        assert stable(a) == stable(b), a.key
