"""``thrustwalk bench``'s stack entries on real processes: a short realtime window of the stack
users run, and one component in a process of its own; nothing left running afterwards.

Only that they run and report what they promise: no assertion on any time or rate.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

import pytest

from thrustwalk.benchmarks.procstat import all_stats, cmdline
from thrustwalk.benchmarks.stack import bench_child

pytestmark = [pytest.mark.integration, pytest.mark.slow]
BENCH = [sys.executable, "-m", "thrustwalk.cli.main", "bench", "--json"]


def _ours(text: str) -> list[int]:
    return [s.pid for s in all_stats() if text in " ".join(cmdline(s.pid))]


def test_stack_realtime_reports_every_figure_and_leaves_nothing_running() -> None:
    out = subprocess.run(
        [*BENCH, "--only", "stack_realtime", "--window", "3", "--warmup", "2"],
        capture_output=True,
        text=True,
        check=False,
        timeout=400,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    doc = json.loads(out.stdout)
    assert {"p50", "p99", "n", "version"} <= set(doc["machine_ref_us"])
    rt = doc["stack_realtime"]
    for key in (
        "overrun_fraction",
        "skipped_ticks",
        "joint_cmd_age_ticks_p50",
        "joint_cmd_age_ticks_p99",
        "thrust_cmd_age_ticks_p50",
        "thrust_cmd_age_ticks_p99",
        "crd_fallbacks",
        "cpu_percent_total",
    ):
        assert rt[key] is not None, key
    assert rt["ticks"] > 0 and rt["states_received"] > 0
    assert rt["joint_cmd_age_ticks_p50"] >= 0 and rt["thrust_cmd_age_ticks_p50"] >= 0
    assert {"sim", "gait", "crd", "mpc", "recorder", "dashboard", "router"} <= set(
        rt["cpu_percent"]
    )
    assert not _ours("robot=bench_rt"), "stack processes left running"


def test_a_component_runs_in_its_own_process_with_its_own_machine_ref() -> None:
    got = bench_child("state_codec_us", argparse.Namespace(n=100), timeout_s=300.0)
    entry = got["state_codec_us"]
    assert entry["n"] == 100 and entry["bytes"] > 0
    assert {"p50", "p99"} <= set(entry["machine_ref_us"])
