"""``thrustwalk eval trot [--json] [--out DIR]`` (E4): the normal-width trot.

configs/scenarios/trot.yaml, roll RMSE and mean thrust for nominal MPC vs CRD MPC (and legs
only), on the real distributed stack (configs/experiments/gaits.yaml). ``OUT/trot.json``,
``OUT/trot_roll.png``.
"""

from __future__ import annotations

import argparse

from thrustwalk.cli.eval_common import add_common, controllers, emit, options


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The common eval arguments (default backend: the real stack)."""
    add_common(parser, backend="stack")


def run(args: argparse.Namespace) -> int:
    """Run the episodes, plot, write, print."""
    from thrustwalk.experiments.gaits import run_gait_eval  # noqa: PLC0415

    result = run_gait_eval("trot", options(args), tuple(args.protocol_overrides), controllers(args))
    return emit(result, args)
