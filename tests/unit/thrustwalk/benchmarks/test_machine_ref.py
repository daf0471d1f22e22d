"""The reference workload is deterministic work with a versioned result shape."""

from __future__ import annotations

from thrustwalk.benchmarks.machine_ref import VERSION, machine_ref_us, workload


def test_workload_is_deterministic() -> None:
    assert workload() == workload()


def test_machine_ref_reports_percentiles_n_and_version() -> None:
    ref = machine_ref_us(n=50)
    assert set(ref) == {"p50", "p99", "n", "version"}
    assert ref["n"] == 50 and ref["version"] == VERSION
    assert 0.0 < ref["p50"] <= ref["p99"]
