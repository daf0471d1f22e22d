"""The stack bench's plumbing: child output, fallback kinds, and failures kept per entry."""

from __future__ import annotations

import argparse
from typing import Any

import pytest

from thrustwalk.benchmarks import stack
from thrustwalk.cli.bench import BENCHES
from thrustwalk.experiments.live_stack import fallback_kind, reason_key


def test_last_json_takes_the_whole_output_or_its_last_object_line() -> None:
    assert stack.last_json('{\n  "a": 1\n}\n') == {"a": 1}
    assert stack.last_json('progress\n{"rtf": 0.5}\n') == {"rtf": 0.5}
    with pytest.raises(ValueError, match="no JSON"):
        stack.last_json("nothing here\n")


def test_a_component_carries_the_machine_ref_of_its_own_process(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    seen: list[list[str]] = []

    def fake_child(argv: list[str], timeout_s: float) -> str:
        seen.append(argv)
        return '{"machine_ref_us": {"p50": 140.0}, "sim_tick_us": {"p50": 700.0}}'

    monkeypatch.setattr(stack, "run_child", fake_child)
    got = stack.bench_child("sim_tick_us", argparse.Namespace(n=123))
    assert got == {"sim_tick_us": {"p50": 700.0, "machine_ref_us": {"p50": 140.0}}}
    assert seen[0][-4:] == ["--only", "sim_tick_us", "--n", "123"]


def test_every_component_is_a_bench_entry_of_its_own() -> None:
    for name in (*stack.COMPONENTS, "inproc_rtf", "stack_lockstep_rtf", "stack_realtime"):
        assert name in BENCHES


def test_a_failing_entry_is_reported_and_the_others_still_run(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    def boom(*_a: Any) -> dict[str, Any]:
        raise RuntimeError("no router")

    def ok(name: str, _args: Any) -> dict[str, Any]:
        return {name: {"p50": 1.0}}

    monkeypatch.setattr(stack, "bench_child", ok)
    monkeypatch.setattr(stack, "bench_lockstep_rtf", boom)
    monkeypatch.setattr(stack, "bench_realtime", lambda _a: {"stack_realtime": {"ticks": 1}})
    out = stack.bench_stack(argparse.Namespace(n=10))
    assert out["stack_lockstep_rtf"] == {"error": "RuntimeError: no router"}
    assert out["stack_realtime"] == {"ticks": 1}
    assert all(out[c] == {"p50": 1.0} for c in stack.COMPONENTS)


def test_fallbacks_are_told_apart_by_cause() -> None:
    assert fallback_kind("no crd prediction yet") == "missing"
    assert fallback_kind("no crd prediction for tick 40 in 0.5 s") == "missing"
    assert fallback_kind("crd prediction 12 ticks old > 10") == "late"
    assert fallback_kind("crd residual 900 rad/s² > 500") == "other"
    assert reason_key("crd prediction 12 ticks old > 10") == "crd prediction # ticks old > #"
