"""``thrustwalk eval tumble FORCE:DIRECTION:SEED ... [--controller nominal] [--set ...]``.

A diagnostic, not part of ``eval all``: reruns push trials of the push protocol in process
and, during the fore-aft tumbles, measures each prop's true roll authority against the
support-point (every foot and the sim's contacts) and free-body thrust models, and the tilt
when a prop is at its limit (thrustwalk/experiments/tumble.py). The trials are the
protocol's: ``--protocol-set onset_s=... --protocol-set phases=...`` place seed SEED's onset
as the sweep does; ``--set`` changes the stack of every trial (e.g. the trot frequency,
``--set gait.gaits.trot.frequency_hz=2.0``).
"""

from __future__ import annotations

import argparse
import sys

from thrustwalk.cli.eval_common import add_override_args


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The trials, the controller, the probe's settings, the config and protocol overrides."""
    parser.add_argument("cases", nargs="+", metavar="FORCE:DIRECTION:SEED", help="e.g. 23.75:+x:12")
    parser.add_argument("--controller", default="nominal", choices=["nominal", "crd"])
    parser.add_argument("--every", type=int, default=10, help="probe period [control ticks]")
    parser.add_argument("--window", type=int, default=50, help="open-loop window [control ticks]")
    parser.add_argument("--delta", type=float, default=4.0, help="thrust step [N]")
    parser.add_argument(
        "--probe-s", type=float, default=1.0, help="probe this long after the onset"
    )
    parser.add_argument("--after-s", type=float, default=1.5, help="run this long after the onset")
    parser.add_argument("--limit-n", type=float, default=28.0, help="a prop 'at its limit' [N]")
    add_override_args(parser)


def run(args: argparse.Namespace) -> int:
    """Run the trials (printing each one's outcome), then the tables; 2 on a bad trial."""
    from thrustwalk.experiments.protocol import PushProtocol, load_protocol  # noqa: PLC0415
    from thrustwalk.experiments.tumble import (  # noqa: PLC0415
        Settings,
        parse_case,
        report_lines,
        run_tumbles,
    )

    try:
        for case in args.cases:
            parse_case(case)
    except ValueError as err:
        print(f"eval tumble: {err}", file=sys.stderr)
        return 2
    protocol = load_protocol(PushProtocol, "push", tuple(args.protocol_overrides), args.configs)
    settings = Settings(
        every=args.every,
        window=args.window,
        delta_n=args.delta,
        probe_s=args.probe_s,
        after_s=args.after_s,
    )
    rec = run_tumbles(
        args.cases,
        protocol,
        args.controller,
        settings,
        overrides=tuple(args.overrides),
        configs_dir=args.configs,
        on_trial=lambda case, fell: print(case, "fell" if fell else "stood", flush=True),
    )
    print("\n".join(report_lines(rec, args.limit_n)))
    return 0
