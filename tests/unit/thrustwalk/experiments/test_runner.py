"""The runner's one loop over an executor: one result per job key, lost tasks reported."""

from __future__ import annotations

from collections.abc import Callable
from concurrent import futures
from typing import Any

import pytest

from thrustwalk.cluster import Workers
from thrustwalk.episode import EpisodeSpec
from thrustwalk.experiments.runner import Job, JobResult, run_on


class LostTaskError(Exception):
    """What this fake cluster raises for a task it lost (Dask: KilledWorker)."""


class Canned(futures.Executor):
    """Answers each job from a table instead of running it: a result, or an exception."""

    def __init__(self, answers: dict[str, JobResult | Exception]) -> None:
        self.answers = answers
        self.submitted: list[str] = []

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> futures.Future[Any]:
        job: Job = args[0]
        self.submitted.append(job.key)
        fut: futures.Future[Any] = futures.Future()
        answer = self.answers[job.key]
        if isinstance(answer, Exception):
            fut.set_exception(answer)
        else:
            fut.set_result(answer)
        return fut


def _job(key: str) -> Job:
    return Job(key, EpisodeSpec(scenario="trot", seed=len(key)))


def _ok(key: str) -> JobResult:
    return JobResult(key, {"ticks": 3}, None, None, "h")


def test_results_come_back_in_job_order_once_each() -> None:
    jobs = [_job("b"), _job("a"), _job("c")]
    ex = Canned({k: _ok(k) for k in "abc"})
    done: list[JobResult] = []
    out = run_on(Workers(ex, "fake"), jobs, "inproc", on_done=done.append)
    assert [r.key for r in out] == ["b", "a", "c"]
    assert sorted(r.key for r in done) == ["a", "b", "c"]
    assert sorted(ex.submitted) == ["a", "b", "c"]


def test_a_lost_task_is_that_jobs_failure_not_a_missing_result() -> None:
    ex = Canned({"a": _ok("a"), "b": LostTaskError("worker died 4 times")})
    out = run_on(Workers(ex, "fake", lost=(LostTaskError,)), [_job("a"), _job("b")], "inproc")
    assert out[0] == _ok("a")
    assert out[1].key == "b" and out[1].error == "task lost: LostTaskError: worker died 4 times"
    assert out[1].config_hash  # of the job's own config


def test_other_executor_errors_propagate() -> None:
    ex = Canned({"a": futures.BrokenExecutor("pool broken")})
    with pytest.raises(futures.BrokenExecutor):
        run_on(Workers(ex, "fake", lost=(LostTaskError,)), [_job("a")], "inproc")


def test_duplicate_job_keys_are_refused() -> None:
    with pytest.raises(ValueError, match=r"unique: \['a'\]"):
        run_on(Workers(Canned({}), "fake"), [_job("a"), _job("a"), _job("b")], "inproc")
