"""``thrustwalk eval sweep-subgrids A.json:CTRL B.json:CTRL`` (40-onset sweeps, say).

A diagnostic, not part of ``eval all``: on how many of the equally spaced 5-onset grids inside
a many-onset sweep, and on what fraction of random 5-onset subsets, both checks of ``eval
sweep`` pass for A against B (thrustwalk/experiments/subgrids.py).
"""

from __future__ import annotations

import argparse
import sys


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """A and B as FILE:CONTROLLER; the random subsets' count and seed."""
    parser.add_argument("a", metavar="A.json:CONTROLLER", help="the controller checked")
    parser.add_argument("b", metavar="B.json:CONTROLLER", help="the one it is checked against")
    parser.add_argument("--subsets", type=int, default=20000, help="random 5-onset subsets")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random subsets")


def run(args: argparse.Namespace) -> int:
    """Check every grid and the random subsets, print them; 2 on bad arguments or files."""
    from thrustwalk.experiments.paired import load_outcomes, parse_file_controller  # noqa: PLC0415
    from thrustwalk.experiments.subgrids import GRID_ONSETS, subgrids  # noqa: PLC0415

    try:
        (a_path, a_name), (b_path, b_name) = map(parse_file_controller, (args.a, args.b))
        a, b = load_outcomes(a_path, a_name), load_outcomes(b_path, b_name)
        res = subgrids(a, b, random_subsets=args.subsets, seed=args.seed)
    except (OSError, ValueError) as err:
        print(f"eval sweep-subgrids: {err}", file=sys.stderr)
        return 2
    n = len(res.grids)
    print(f"{n} equally spaced {GRID_ONSETS}-onset grids; per force {a_name} / {b_name}")
    for k, g in enumerate(res.grids):
        per_force = " ".join(f"{n_a}/{n_b}" for n_a, n_b in g.per_force)
        print(f"offset {k}: every force {g.every_force!s:<5} overall {g.overall!s:<5} {per_force}")
    print(f"both checks pass on {res.grids_passed} of {n} grids")
    print(
        f"random {GRID_ONSETS}-onset subsets (seed {args.seed}): both pass on "
        f"{res.random_passed / res.random_subsets:.3f} of {res.random_subsets}"
    )
    return 0
