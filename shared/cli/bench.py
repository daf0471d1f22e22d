"""``thrustwalk bench``: costs that matter for the control loop, as medians and p99.

Each entry is measured in this run against a baseline measured in the same run where one
exists (the bus against raw TCP). Entries are registered in ``BENCHES``; each returns a dict.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable
from typing import Any

from shared.benchmarks.transport import bench_transport

#: name -> function(args) returning its JSON entries. Later issues add theirs.
BENCHES: dict[str, Callable[[argparse.Namespace], dict[str, Any]]] = {
    "transport": bench_transport,
    "sim": lambda a: __import__("shared.benchmarks.sim", fromlist=["*"]).bench_sim(a),
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``bench [--json] [--only NAME ...] [--n N]``."""
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--only", nargs="*", default=None, help=f"subset of {sorted(BENCHES)}")
    parser.add_argument("--n", type=int, default=2000, help="samples per measurement")


def run(args: argparse.Namespace) -> int:
    """Run the selected benches and print their results."""
    out: dict[str, Any] = {}
    for name, fn in BENCHES.items():
        if args.only is None or name in args.only:
            out.update(fn(args))
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        for key, value in out.items():
            print(f"{key:<24} {value}")
    return 0
