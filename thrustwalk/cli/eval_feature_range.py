"""``thrustwalk eval feature-range CHECKPOINT DATA_DIR [--set KEY=VALUE ...]``.

A diagnostic, not part of ``eval all``: the percentiles of the per-sample largest feature
|z-score| over CHECKPOINT's training split (its episodes read from DATA_DIR) and the trust
region ``mpc.crd.trust_z`` they give (thrustwalk/experiments/feature_range.py).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from shared.args import add_config_args


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Checkpoint, data directory and the config arguments."""
    parser.add_argument("checkpoint", type=Path, help="CRD checkpoint (.npz)")
    parser.add_argument("data", type=Path, help="directory holding its training episodes")
    add_config_args(parser)


def run(args: argparse.Namespace) -> int:
    """Load, measure, print; 2 when the checkpoint or the data cannot be read."""
    from shared.args import load_from_args  # noqa: PLC0415
    from shared.crd_checkpoint import CheckpointError  # noqa: PLC0415
    from thrustwalk.experiments.feature_range import measure, report_lines  # noqa: PLC0415

    try:
        res = measure(args.checkpoint, args.data, load_from_args(args))
    except (OSError, ValueError, CheckpointError) as err:
        print(f"eval feature-range: {err}", file=sys.stderr)
        return 2
    print("\n".join(report_lines(res)))
    return 0
