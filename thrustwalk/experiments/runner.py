"""Run many episodes in parallel, with a progress bar, on one of two backends.

Episodes run one per task on local spawned worker processes or on the workers of a Dask
cluster (``--scheduler``, thrustwalk/cluster.py): the same loop (:func:`run_on`) over either
executor. An episode is a pure function of its ``Job`` (same spec, same seed: same states), so
where it ran does not change its result.

* ``stack``: ``thrustwalk.episode.run_episode``, the real distributed stack (router + one process
  per service, lockstep); the default of every single-episode-per-controller eval.
* ``inproc``: ``thrustwalk.experiments.inproc.run_inproc``, the same cores in one process, same
  states (verified by tests/integration/test_experiments_eval.py); the sweep's default, since
  on this 2-core machine it is 2-4x faster and it can stop an episode at its fall.

A job that fails is retried twice (on a loaded machine the distributed stack's start-up can
miss ``lockstep.startup_timeout_s``) and then reported with its error, never dropped. A stack episode whose observer saw fewer states than
the plant published is such a failure: its metrics would be wrong, not just incomplete.
"""

from __future__ import annotations

import sys
import time
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from shared.config import CONFIGS_DIR
from thrustwalk.cluster import Workers, as_done, episode_workers
from thrustwalk.episode import EpisodeError, EpisodeResult, EpisodeSpec, run_episode
from thrustwalk.experiments.criteria import PushOutcome, judge_push
from thrustwalk.experiments.results import config_hash
from thrustwalk.metrics import Trace

Backend = Literal["stack", "inproc"]
BACKENDS: tuple[Backend, ...] = ("stack", "inproc")
_ATTEMPTS = 3
_BACKOFF_S = 10.0  # before a retry: a start-up that timed out under load may just be slow


@dataclass(frozen=True)
class Job:
    """One episode to run; ``onset_s`` set = a push trial, judged by ``criteria.judge_push``."""

    key: str
    spec: EpisodeSpec
    onset_s: float | None = None
    keep_trace: bool = False  # return the trace (for plots)


@dataclass
class JobResult:
    """What came back: the episode's metrics, the verdict, the trace if asked, or the error."""

    key: str
    metrics: dict[str, Any]
    outcome: PushOutcome | None
    trace: Trace | None
    config_hash: str
    error: str | None = None
    attempts: int = 1


def _episode(job: Job, backend: Backend) -> EpisodeResult:
    trace = job.keep_trace or job.onset_s is not None
    if backend == "inproc":
        from thrustwalk.experiments.inproc import run_inproc  # noqa: PLC0415 (PyBullet, OSQP)

        return run_inproc(job.spec, keep_trace=trace, stop_on_fall=job.onset_s is not None)
    result = run_episode(job.spec, keep_trace=trace)
    cfg = result.config
    expected = round(cfg.scenario.duration_s * cfg.rates.control_hz) + 1 if cfg else 0
    if result.metrics["ticks"] < expected:
        raise EpisodeError(
            f"the observer saw {result.metrics['ticks']} of {expected} states "
            "(its subscription missed the plant)"
        )
    return result


def run_job(job: Job, backend: Backend) -> JobResult:
    """Run one job (on a local or cluster worker); never raises for an episode failure."""
    error = ""
    for attempt in range(1, _ATTEMPTS + 1):
        try:
            result = _episode(job, backend)
        except Exception as err:  # the message names the process; reported, then retried
            error = f"{type(err).__name__}: {err}"
            time.sleep(_BACKOFF_S if attempt < _ATTEMPTS else 0.0)
            continue
        outcome = None
        if job.onset_s is not None and result.trace is not None:
            outcome = judge_push(
                np.asarray(result.trace.t_s),
                np.asarray(result.trace.roll_rad),
                onset_s=job.onset_s,
                fall_time_s=result.metrics["fall_time_s"],
            )
        trace = result.trace if job.keep_trace else None
        chash = config_hash(result.config or job.spec.load())
        return JobResult(job.key, result.metrics, outcome, trace, chash, attempts=attempt)
    chash = config_hash(job.spec.load())
    return JobResult(job.key, {}, None, None, chash, error=error, attempts=_ATTEMPTS)


def run_jobs(
    jobs: Sequence[Job],
    *,
    backend: Backend,
    n_jobs: int = 2,
    scheduler: str | None = None,
    desc: str = "eval",
    progress: bool = True,
) -> list[JobResult]:
    """Run every job, one episode per task: ``n_jobs`` at a time in spawned worker processes,
    or on the workers of the Dask ``scheduler`` (``thrustwalk.cluster``); results in job order."""
    from tqdm import tqdm  # noqa: PLC0415

    configs_dir = jobs[0].spec.configs_dir if jobs else CONFIGS_DIR
    bar = tqdm(total=len(jobs), desc=desc, unit="ep", file=sys.stderr, disable=not progress)
    t0 = time.monotonic()
    try:
        with episode_workers(n_jobs, scheduler, configs_dir) as workers:
            out = run_on(workers, jobs, backend, on_done=lambda r: _note(r, bar))
    finally:
        bar.close()
    failed = sum(r.error is not None for r in out)
    print(
        f"{desc}: {len(jobs)} episodes ({failed} failed) in {time.monotonic() - t0:.0f} s "
        f"on {workers.description}, backend {backend}",
        file=sys.stderr,
    )
    return out


def run_on(
    workers: Workers,
    jobs: Sequence[Job],
    backend: Backend,
    on_done: Callable[[JobResult], object] = lambda _r: None,
) -> list[JobResult]:
    """Run every job as one task of ``workers``; ``on_done`` once per job as it finishes.

    Results are keyed by ``Job.key`` (keys must be unique): each job gives exactly one result,
    whichever worker ran it and however often its task was rerun. A task the executor lost
    (``workers.lost``, e.g. Dask's ``KilledWorker`` after repeated worker deaths) is reported as
    that job's failure; any other executor error (a broken local pool) propagates.
    """
    by_key = {job.key: job for job in jobs}
    if len(by_key) != len(jobs):
        dups = sorted(k for k, n in Counter(j.key for j in jobs).items() if n > 1)
        raise ValueError(f"job keys must be unique: {dups}")
    out: dict[str, JobResult] = {}
    calls = {job.key: (job, backend) for job in jobs}
    with as_done(workers.executor, run_job, calls) as done:
        for key, fut in done:
            try:
                result = fut.result()
            except workers.lost as err:
                error = f"task lost: {type(err).__name__}: {err}"
                chash = config_hash(by_key[key].spec.load())
                result = JobResult(key, {}, None, None, chash, error=error)
            out[key] = result
            on_done(result)
    return [out[job.key] for job in jobs]


def _note(result: JobResult, bar: Any) -> JobResult:
    if result.error is not None:
        bar.write(f"{result.key}: FAILED after {result.attempts} attempts: {result.error}")
    bar.update(1)
    return result
