"""Where episodes run: the scheduler's address, and the one submit-and-collect loop."""

from __future__ import annotations

import threading
from collections.abc import Callable
from concurrent import futures
from typing import Any

import pytest

from thrustwalk.cluster import SCHEDULER_ENV, as_done, scheduler_address


def test_the_flag_wins_over_the_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(SCHEDULER_ENV, raising=False)
    assert scheduler_address(None) is None
    monkeypatch.setenv(SCHEDULER_ENV, "tcp://10.0.0.2:8786")
    assert scheduler_address(None) == "tcp://10.0.0.2:8786"
    assert scheduler_address("tcp://127.0.0.1:8786") == "tcp://127.0.0.1:8786"
    monkeypatch.setenv(SCHEDULER_ENV, "")
    assert scheduler_address(None) is None


class Deferred(futures.Executor):
    """Holds every call until ``release``; then runs them in submission order, in this thread."""

    def __init__(self) -> None:
        self.calls: list[tuple[futures.Future[Any], Callable[..., Any], tuple[Any, ...]]] = []

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> futures.Future[Any]:
        fut: futures.Future[Any] = futures.Future()
        self.calls.append((fut, fn, args))
        return fut

    def release(self, n: int) -> None:
        for fut, fn, args in self.calls[:n]:
            if fut.set_running_or_notify_cancel():
                fut.set_result(fn(*args))


def test_each_key_comes_back_once_with_its_own_result() -> None:
    ex = Deferred()
    calls = {f"k{i}": (i,) for i in range(5)}
    with as_done(ex, lambda i: i * 10, calls) as done:
        threading.Timer(0.05, ex.release, args=(5,)).start()
        got = dict((key, fut.result()) for key, fut in done)
    assert got == {f"k{i}": i * 10 for i in range(5)}


def test_leaving_early_cancels_what_has_not_started() -> None:
    ex = Deferred()
    with as_done(ex, lambda i: i, {"a": (1,), "b": (2,), "c": (3,)}) as done:
        ex.release(1)
        key, _ = next(iter(done))
    assert key == "a"
    assert [f.cancelled() for f, _, _ in ex.calls] == [False, True, True]
