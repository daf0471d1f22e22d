"""``thrustwalk eval sweep-paired A.json:CTRL B.json:CTRL`` (or ``FILE CTRL_A CTRL_B``).

A diagnostic, not part of ``eval all``: two controllers' sweep JSONs compared trial for
trial (thrustwalk/experiments/paired.py). Per cell (all, each force, each direction, each
force and direction): the trials both ran, each one's successes, the trials only one of them
recovers, and the two-sided sign-test p on those.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Two FILE:CONTROLLER, or one FILE and two controllers in it."""
    parser.add_argument(
        "sweeps",
        nargs="+",
        metavar="FILE:CONTROLLER",
        help="A.json:crd B.json:nominal, or FILE crd nominal (both in one sweep JSON)",
    )


def sweeps(args: list[str]) -> tuple[tuple[Path, str], tuple[Path, str]]:
    """The (file, controller) of A and of B the positional arguments name."""
    from thrustwalk.experiments.paired import parse_file_controller  # noqa: PLC0415

    if len(args) == 3:
        return (Path(args[0]), args[1]), (Path(args[0]), args[2])
    if len(args) == 2:
        return parse_file_controller(args[0]), parse_file_controller(args[1])
    raise ValueError("give A.json:CONTROLLER B.json:CONTROLLER, or FILE CONTROLLER CONTROLLER")


def run(args: argparse.Namespace) -> int:
    """Load both sweeps, print the paired table; 2 on bad arguments or files."""
    from thrustwalk.experiments.paired import load_outcomes, paired_table  # noqa: PLC0415

    try:
        (a_path, a_name), (b_path, b_name) = sweeps(args.sweeps)
        a, b = load_outcomes(a_path, a_name), load_outcomes(b_path, b_name)
    except (OSError, ValueError) as err:
        print(f"eval sweep-paired: {err}", file=sys.stderr)
        return 2
    common = set(a) & set(b)
    if len(common) != len(a) or len(common) != len(b):
        print(f"warning: {len(a)} / {len(b)} trials, {len(common)} in both", file=sys.stderr)
    print(
        f"{'cell':<12} {'n':>5} {a_name:>8} {b_name:>8} {'only ' + a_name:>12} "
        f"{'only ' + b_name:>12} {'p':>6}"
    )
    for key, c in paired_table(a, b):
        print(
            f"{key:<12} {c.trials:>5} {c.a:>8} {c.b:>8} {c.only_a:>12} {c.only_b:>12} {c.p:>6.3f}"
        )
    return 0
