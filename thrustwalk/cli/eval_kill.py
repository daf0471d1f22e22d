"""``thrustwalk eval kill [--targets gait mpc ...] [--json] [--set ...]``.

Not part of ``eval all``: starts the realtime stack as ``thrustwalk up`` does (private ports),
SIGKILLs each target process in turn, and reports how long until its replacement reported in,
whether the robot stood throughout, and the plant's controlled stops while its controllers were
silent; then SIGKILLs ``up`` and reports how long until nothing of the stack was left
(thrustwalk/experiments/kill.py). Exit 0 when every trial rejoined with the robot standing and
nothing outlived ``up``.
"""

from __future__ import annotations

import argparse
import sys

from thrustwalk.cli.eval_common import add_override_args


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Targets, times, output, and config overrides for the stack."""
    from thrustwalk.experiments.kill import TARGETS  # noqa: PLC0415

    parser.add_argument("--targets", nargs="+", default=list(TARGETS), choices=TARGETS)
    parser.add_argument("--scenario", default="stand", help="the scenario the stack runs")
    parser.add_argument("--controller", default="crd", choices=["none", "nominal", "crd"])
    parser.add_argument("--settle-s", type=float, default=3.0, help="before each kill")
    parser.add_argument("--watch-s", type=float, default=8.0, help="watched after each kill")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    add_override_args(parser, protocol=False)


def run(args: argparse.Namespace) -> int:
    """Run the trials (a line each on stderr as they finish), then the table or JSON."""
    import msgspec  # noqa: PLC0415

    from thrustwalk.experiments.kill import KillProtocol, run_kill, table_lines  # noqa: PLC0415
    from thrustwalk.experiments.live_stack import LiveStackError  # noqa: PLC0415

    protocol = KillProtocol(
        overrides=(
            f"scenario=scenarios/{args.scenario}.yaml",
            f"mpc.mode={args.controller}",
            *args.overrides,
        ),
        targets=tuple(args.targets),
        settle_s=args.settle_s,
        watch_s=args.watch_s,
    )
    try:
        result = run_kill(
            protocol,
            on_trial=lambda t: print(
                f"{t.target}: rejoined {t.rejoined_s} s, {'ok' if t.ok else 'FAILED'}",
                file=sys.stderr,
                flush=True,
            ),
        )
    except (LiveStackError, RuntimeError) as err:
        print(f"eval kill: {err}", file=sys.stderr)
        return 1
    if args.json:
        print(msgspec.json.encode(result).decode())
    else:
        print("\n".join(table_lines(result)))
    every = all(t.ok for t in result.trials)
    return 0 if every and result.up_left_after_s is not None else 1
