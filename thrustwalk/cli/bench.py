"""``thrustwalk bench``: costs that matter for the control loop, as medians and p99.

Each entry is measured in this run against a baseline measured in the same run where one
exists (the bus against raw TCP). Every run also times a fixed CPU workload first,
``machine_ref_us`` (thrustwalk/benchmarks/machine_ref.py), so figures from different days and
machines can be read against it. Entries are registered in ``BENCHES``; each returns a dict.

``--only stack`` (thrustwalk/benchmarks/stack.py) runs the per-component entries each in a
process of its own, the in-process chain's RTF, the lockstep stack's RTF and the realtime stack
as a user starts it (``--window`` seconds after ``--warmup``; ``--page``: then again with a
dashboard page open in headless Chromium).
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from collections.abc import Callable
from typing import Any

#: name -> "module:function"; the function takes the parsed args and returns its JSON entries.
#: Imported only when selected, so one bench's heavy dependencies never slow another.
BENCHES: dict[str, str] = {
    "transport": "thrustwalk.benchmarks.transport:bench_transport",
    "auth": "thrustwalk.benchmarks.auth:bench_auth",
    "sim": "thrustwalk.benchmarks.sim:bench_sim",
    "crd": "thrustwalk.benchmarks.crd:bench_crd",
    "mpc": "thrustwalk.benchmarks.mpc:bench_mpc",
    "gait": "thrustwalk.benchmarks.gait:bench_gait",
    "dashboard_rtf": "thrustwalk.benchmarks.dashboard_rtf:bench_dashboard_rtf",
    "state_codec_us": "thrustwalk.benchmarks.codec:bench_codec",
    # one figure each, as ``--only stack`` runs them in processes of their own
    "sim_tick_us": "thrustwalk.benchmarks.sim:bench_sim_tick",
    "gait_tick_us": "thrustwalk.benchmarks.gait:bench_gait_tick",
    "crd_predict_us": "thrustwalk.benchmarks.crd:bench_crd_predict",
    "mpc_step_us_h20": "thrustwalk.benchmarks.mpc:bench_mpc_step_h20",
    "inproc_rtf": "thrustwalk.benchmarks.stack:bench_inproc_rtf",
    "stack_lockstep_rtf": "thrustwalk.benchmarks.stack:bench_lockstep_rtf",
    "stack_realtime": "thrustwalk.benchmarks.stack:bench_realtime",
    "stack_realtime_page": "thrustwalk.benchmarks.stack:bench_realtime_page",
    "stack": "thrustwalk.benchmarks.stack:bench_stack",
    "push_flood": "thrustwalk.benchmarks.push_flood:bench_push_flood",
    "stack_profile": "thrustwalk.benchmarks.profile:bench_profile",
}
#: Run only when named in ``--only``: they take minutes, need a browser, or repeat a figure of
#: a default entry on its own.
OPT_IN = frozenset(
    {
        "dashboard_rtf",
        "sim_tick_us",
        "gait_tick_us",
        "crd_predict_us",
        "mpc_step_us_h20",
        "inproc_rtf",
        "stack_lockstep_rtf",
        "stack_realtime",
        "stack_realtime_page",
        "stack",
        "push_flood",
        "stack_profile",
    }
)


def load_bench(name: str) -> Callable[[argparse.Namespace], dict[str, Any]]:
    """The function registered as ``name``."""
    module, _, func = BENCHES[name].partition(":")
    fn: Callable[[argparse.Namespace], dict[str, Any]] = getattr(
        importlib.import_module(module), func
    )
    return fn


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``bench [--json] [--only NAME ...] [--n N] [--pairs P]``."""
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--only", nargs="*", default=None, help=f"subset of {sorted(BENCHES)}")
    parser.add_argument("--n", type=int, default=2000, help="samples per measurement")
    parser.add_argument(
        "--pairs", type=int, default=5, help="dashboard_rtf: closed/open trial pairs"
    )
    parser.add_argument(
        "--window",
        type=float,
        default=60.0,
        help="stack_realtime: seconds measured; stack_profile: seconds per process",
    )
    parser.add_argument(
        "--warmup",
        type=float,
        default=10.0,
        help="stack_realtime, stack_profile: seconds before the window",
    )
    parser.add_argument(
        "--page",
        action="store_true",
        help="stack_realtime: then measure again with a dashboard page open (Chromium)",
    )
    parser.add_argument("--verbose", action="store_true", help="show the stack's own output")


def selected(only: list[str] | None) -> list[str]:
    """The benches to run, in registry order: every default one, or those named in ``only``."""
    if only is None:
        return [name for name in BENCHES if name not in OPT_IN]
    unknown = sorted(set(only) - set(BENCHES))
    if unknown:
        raise ValueError(f"unknown bench {unknown}; choose from {sorted(BENCHES)}")
    return [name for name in BENCHES if name in only]


def run(args: argparse.Namespace) -> int:
    """Run the selected benches and print their results."""
    try:
        names = selected(args.only)
    except ValueError as err:
        print(f"bench: {err}", file=sys.stderr)
        return 2
    from thrustwalk.benchmarks.machine_ref import machine_ref_us  # noqa: PLC0415

    out: dict[str, Any] = {"machine_ref_us": machine_ref_us()}
    for name in names:
        out.update(load_bench(name)(args))
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        for key, value in out.items():
            print(f"{key:<24} {value}")
    failed = [k for k, v in out.items() if isinstance(v, dict) and "error" in v]
    if failed:
        print(f"bench: failed: {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0
