"""``thrustwalk eval estop [--controller crd] [--phases 20] [--json] [--set ...]``.

Not part of ``eval all``: engages the e-stop at ``--phases`` phases spread evenly over one trot
period (after ``--settle-s`` of trotting), holds it ``--hold-s``, releases it, and checks that
the robot stopped on its legs and trotted again (thrustwalk/experiments/estop.py says how each
is judged). Lockstep through the in-process chain; each trial is a fork of the one shared trot.
Prints a table and the summary ("20 of 20: ..."); exit code 0 when every trial passes.
"""

from __future__ import annotations

import argparse
import sys

from thrustwalk.cli.eval_common import add_override_args


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The controller, the protocol's times and counts, the config overrides."""
    parser.add_argument("--controller", default="crd", choices=["none", "nominal", "crd"])
    parser.add_argument("--scenario", default="trot", help="a walking scenario")
    parser.add_argument("--phases", type=int, default=20, help="engagements over one period")
    parser.add_argument("--settle-s", type=float, default=4.0, help="trot this long first")
    parser.add_argument("--hold-s", type=float, default=2.0, help="engaged this long")
    parser.add_argument("--after-s", type=float, default=4.0, help="run this long after release")
    parser.add_argument("--jobs", type=int, default=2, help="trials (forks) at a time")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    add_override_args(parser, protocol=False)


def run(args: argparse.Namespace) -> int:
    """Run the trials (one line each on stderr as they finish), then the table or JSON."""
    import msgspec  # noqa: PLC0415

    from thrustwalk.experiments.estop import (  # noqa: PLC0415
        EStopProtocol,
        run_estop,
        table_lines,
    )

    if args.phases < 1:
        print("eval estop: --phases must be at least 1", file=sys.stderr)
        return 2
    protocol = EStopProtocol(
        scenario=args.scenario,
        controller=args.controller,
        phases=args.phases,
        settle_s=args.settle_s,
        hold_s=args.hold_s,
        after_s=args.after_s,
        overrides=tuple(args.overrides),
        configs_dir=args.configs,
    )
    try:
        result = run_estop(
            protocol,
            n_jobs=args.jobs,
            on_trial=lambda t: print(
                f"trial {t.index}: phase {t.phase:.2f}, {'ok' if t.ok else 'FAILED'}",
                file=sys.stderr,
                flush=True,
            ),
        )
    except ValueError as err:
        print(f"eval estop: {err}", file=sys.stderr)
        return 2
    if args.json:
        print(msgspec.json.encode(result).decode())
    else:
        print("\n".join(table_lines(result)))
    return 0 if result.passed == len(result.trials) else 1
