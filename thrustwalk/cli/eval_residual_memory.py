"""``thrustwalk eval residual-memory DATA_DIR [--set KEY=VALUE ...]``.

A diagnostic, not part of ``eval all``: the autocorrelation of the CRD training target at lags
of whole MPC steps on DATA_DIR's training split, and the τ ``thrustwalk train`` would store
(thrustwalk/experiments/residual_memory.py). ``--set`` changes the config the target is taken
with, e.g. ``--set crd.data.moment_reference=com``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from shared.args import add_config_args


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The data directory and the config arguments."""
    parser.add_argument("data", type=Path, help="episodes (thrustwalk collect --out)")
    add_config_args(parser)


def run(args: argparse.Namespace) -> int:
    """Load, measure, print; 2 when the data cannot be read."""
    from shared.args import load_from_args  # noqa: PLC0415
    from thrustwalk.experiments.residual_memory import measure, report_lines  # noqa: PLC0415

    try:
        res = measure(args.data, load_from_args(args))
    except (OSError, ValueError) as err:
        print(f"eval residual-memory: {err}", file=sys.stderr)
        return 2
    print("\n".join(report_lines(res)))
    return 0
