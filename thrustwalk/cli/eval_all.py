"""``thrustwalk eval all [--out docs/results] [--jobs 2]``: every evaluation, then the report.

Runs E1 (``eval offline``), E2 (``push``), the sweep, E3 (``cat``), E4 (``trot``) and E5
(``transfer``) in that order, each as its own ``thrustwalk eval`` command (so the report's
commands are exactly what ran), collects their ``OUT/<eval>.json``, and writes ``OUT/README.md``
with the tables, plots, commands, seeds and package versions. An eval that fails is reported
in the README with its exit code; the others still run.
"""

from __future__ import annotations

import argparse
from pathlib import Path

DEFAULT_OUT = Path("docs/results")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Output directory, jobs, which evals, extra per-episode overrides."""
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="report directory")
    parser.add_argument("--jobs", type=int, default=2, help="episodes run at the same time")
    parser.add_argument(
        "--only", default=None, help="comma-separated subset: offline,push,sweep,cat,trot,transfer"
    )
    parser.add_argument(
        "--report-only", action="store_true", help="only rewrite OUT/README.md from OUT/*.json"
    )
    parser.add_argument("--json", action="store_true", help="print the run summary as JSON")


def run(args: argparse.Namespace) -> int:
    """Run the evals, write the report; 0 when every eval ran."""
    from thrustwalk.experiments.suite import run_suite  # noqa: PLC0415

    only = [s.strip() for s in args.only.split(",")] if args.only else None
    return run_suite(
        args.out, n_jobs=args.jobs, only=only, report_only=args.report_only, as_json=args.json
    )
