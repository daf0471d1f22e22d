"""``thrustwalk bench``: costs that matter for the control loop, as medians and p99.

Each entry is measured in this run against a baseline measured in the same run where one
exists (the bus against raw TCP). Entries are registered in ``BENCHES``; each returns a dict.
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
    "sim": "thrustwalk.benchmarks.sim:bench_sim",
    "crd": "thrustwalk.benchmarks.crd:bench_crd",
    "mpc": "thrustwalk.benchmarks.mpc:bench_mpc",
    "gait": "thrustwalk.benchmarks.gait:bench_gait",
    "dashboard_rtf": "thrustwalk.benchmarks.dashboard_rtf:bench_dashboard_rtf",
}
#: Run only when named in ``--only``: they take minutes or need a browser.
OPT_IN = frozenset({"dashboard_rtf"})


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
    out: dict[str, Any] = {}
    for name in names:
        out.update(load_bench(name)(args))
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        for key, value in out.items():
            print(f"{key:<24} {value}")
    return 0
