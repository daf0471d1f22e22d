"""``thrustwalk eval cat [--json] [--out DIR]`` (E3): the 1.5 Hz narrow cat gait.

configs/scenarios/cat.yaml, roll RMSE for legs only, nominal MPC and CRD MPC, on the real
distributed stack (configs/experiments/gaits.yaml). ``OUT/cat.json``, ``OUT/cat_roll.png``.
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

    result = run_gait_eval("cat", options(args), tuple(args.protocol_overrides), controllers(args))
    return emit(result, args)
