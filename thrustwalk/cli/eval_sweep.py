"""``thrustwalk eval sweep [--json] [--out DIR] [--jobs 2] [--backend inproc|stack]``.

Success rate (recovered, no fall: thrustwalk/experiments/criteria.py) over push force 5-40 N x
directions ±y, ±x x 5 seeds (push onsets across the gait cycle), 0.5 s pushes, for legs only,
nominal MPC and CRD MPC (configs/experiments/push.yaml). Episodes run in ``--jobs`` worker
processes with a progress bar; the default backend runs the services' cores in one process
per episode (identical states, 2-4x faster here, stops at a fall); ``--backend stack`` runs
every episode on the distributed stack. ``OUT/sweep.json`` and ``OUT/sweep_success.png``.
"""

from __future__ import annotations

import argparse

from thrustwalk.cli.eval_common import add_common, controllers, emit, options


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The common eval arguments (default backend: in-process)."""
    add_common(parser, backend="inproc")


def run(args: argparse.Namespace) -> int:
    """Run the sweep, plot, write, print."""
    from thrustwalk.experiments.protocol import PushProtocol, load_protocol  # noqa: PLC0415
    from thrustwalk.experiments.push import run_sweep  # noqa: PLC0415

    protocol = load_protocol(PushProtocol, "push", tuple(args.protocol_overrides), args.configs)
    return emit(run_sweep(protocol, options(args), controllers(args)), args)
