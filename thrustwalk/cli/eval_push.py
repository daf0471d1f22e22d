"""``thrustwalk eval push [--json] [--out DIR]`` (E2, the paper's Fig. 6).

Trot for 2 s, then 15 N along +y for 0.5 s (configs/experiments/push.yaml), for legs only,
nominal MPC and CRD MPC, on the real distributed stack. Per controller: fell, recovered,
recovery time, max roll (criterion: thrustwalk/experiments/criteria.py); ``OUT/push.json`` and
``OUT/push_roll.png`` (roll over time, the push window shaded, the recovery band dashed).
"""

from __future__ import annotations

import argparse

from thrustwalk.cli.eval_common import add_common, controllers, emit, options


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The common eval arguments (default backend: the real stack)."""
    add_common(parser, backend="stack")


def run(args: argparse.Namespace) -> int:
    """Run E2, plot, write, print."""
    from thrustwalk.experiments.protocol import PushProtocol, load_protocol  # noqa: PLC0415
    from thrustwalk.experiments.push import run_e2  # noqa: PLC0415

    protocol = load_protocol(PushProtocol, "push", tuple(args.protocol_overrides), args.configs)
    return emit(run_e2(protocol, options(args), controllers(args)), args)
