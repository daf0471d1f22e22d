"""``thrustwalk eval offline [--model FILE] [--data DIR] [--json] [--out DIR]`` (E1).

Per-axis RMSE of ω̇ (BODY frame, rad/s²) on held-out episodes for the nominal thrust model
and for nominal + CRD, against the simulator's ground truth; contact-prediction accuracy; and
the paper's Fig. 5 (``DIR/e1_offline.png``). Uses the numpy network the service runs.

Held out means never trained on: by default the episodes are a fresh collection with their own
seed (``data/crd/heldout``, collected on first use), and from any ``--data DIR`` every episode
whose content hash is in the checkpoint's train or validation split is excluded (and counted).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from shared.args import add_config_args, setup_logging
from thrustwalk.cli import collect

DEFAULT_DATA = Path("data/crd/heldout")
DEFAULT_SEED = 1000  # the shipped model was trained on collect --seed 0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Model, data, collection of a fresh held-out set, output."""
    parser.add_argument("--model", type=Path, default=None, help="checkpoint (crd.checkpoint)")
    parser.add_argument(
        "--data", type=Path, default=None, help=f"episodes (default {DEFAULT_DATA})"
    )
    parser.add_argument("--episodes", type=int, default=8, help="held-out episodes to collect")
    parser.add_argument("--seed", type=int, default=DEFAULT_SEED, help="held-out collection seed")
    parser.add_argument("--jobs", type=int, default=2, help="parallel episodes when collecting")
    parser.add_argument("--out", type=Path, default=Path("artifacts/eval_offline"))
    parser.add_argument("--json", action="store_true", help="print the metrics as one JSON object")
    parser.add_argument("--check", action="store_true", help="exit 1 unless CRD wins on all axes")
    add_config_args(parser)


def collect_heldout(args: argparse.Namespace, data: Path) -> int:
    """``thrustwalk collect`` of a fresh held-out set into ``data`` (seed ``args.seed``)."""
    ns = argparse.Namespace(**vars(args))
    ns.episodes, ns.out, ns.first, ns.force, ns.retries = args.episodes, data, 0, False, 2
    print(
        f"eval offline: collecting {args.episodes} held-out episodes into {data}", file=sys.stderr
    )
    return collect.run(ns)


def run(args: argparse.Namespace) -> int:
    """Collect the held-out set if needed, evaluate, plot, print (thrustwalk/learn/offline_eval.py)."""
    setup_logging(args.log_level, "eval")
    from thrustwalk.learn import offline_eval as offline  # noqa: PLC0415 (numpy/matplotlib work only when it runs)

    missing = args.data is None and not offline.has_episodes(DEFAULT_DATA)
    if missing and collect_heldout(args, DEFAULT_DATA) != 0:
        print("eval offline: collecting the held-out set failed", file=sys.stderr)
        return 1
    return offline.run_offline(args, args.data or DEFAULT_DATA)
