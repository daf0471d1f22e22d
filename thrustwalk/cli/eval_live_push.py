"""``thrustwalk eval live-push [--pushes 25] [--force 25] [--seed 0] [--json]``.

Checks that the live robot is the validated one: starts the realtime stack as ``thrustwalk up``
does (trot, CRD MPC, every process of configs/stack.yaml, private ports), sends ``--pushes``
pushes of ``--force`` N for the protocol's 0.5 s the way ``thrustwalk push`` does, at random
gait phases and in random directions among ±x, ±y (``--seed``), judges each with the lockstep
sweep's own criterion, and prints the live success rate beside the lockstep sweep's at the same
force (with its n and source). See thrustwalk/experiments/live_push.py for the protocol.
``--out DIR`` also writes ``DIR/live_push.json``. Exit 1 when the stack failed or no push
could be judged; the rates themselves never change the exit code.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from thrustwalk.cli.eval_common import add_override_args


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Pushes, force, seed, frame, where the lockstep rate comes from, output."""
    parser.add_argument("--pushes", type=int, default=25, help="pushes to send")
    parser.add_argument("--force", type=float, default=25.0, help="push force [N]")
    parser.add_argument("--seed", type=int, default=0, help="seeds directions and waits")
    parser.add_argument(
        "--frame",
        choices=("heading", "world"),
        default="heading",
        help="±x/±y along the robot's heading at the push (default) or the world axes",
    )
    parser.add_argument(
        "--reset-each", action="store_true", help="reset the plant before every push"
    )
    parser.add_argument(
        "--sweep",
        type=Path,
        action="append",
        default=None,
        metavar="FILE",
        help="sweep results to read the lockstep rate from (default: docs/results/sweep40/"
        "crd.json, then docs/results/sweep.json)",
    )
    parser.add_argument("--json", action="store_true", help="print the result as one JSON object")
    parser.add_argument("--out", type=Path, default=None, help="also write DIR/live_push.json")
    add_override_args(parser)
    parser.add_argument("--verbose", action="store_true", help="show the stack's own output")


def run(args: argparse.Namespace) -> int:
    """Run the check, print both rates."""
    from thrustwalk.experiments.live_push import (  # noqa: PLC0415
        SWEEP_SOURCES,
        LivePushPlan,
        LiveTrial,
        run_live_push,
    )
    from thrustwalk.experiments.live_stack import LiveStackError  # noqa: PLC0415
    from thrustwalk.experiments.protocol import PushProtocol, load_protocol  # noqa: PLC0415

    protocol = load_protocol(PushProtocol, "push", tuple(args.protocol_overrides), args.configs)
    plan = LivePushPlan(
        pushes=args.pushes,
        force_n=args.force,
        seed=args.seed,
        frame=args.frame,
        reset_each=args.reset_each,
    )

    def progress(t: LiveTrial) -> None:
        verdict = (
            t.error
            if t.recovered is None
            else ("recovered" if t.recovered else "FELL")
            + f", max roll {t.max_roll_deg}°, onset {t.onset_s} s"
        )
        print(f"push {t.index + 1}/{plan.pushes} {t.direction}: {verdict}", file=sys.stderr)

    try:
        result = run_live_push(
            plan,
            protocol,
            overrides=tuple(args.overrides),
            configs_dir=args.configs,
            sweep_sources=tuple(args.sweep) if args.sweep else SWEEP_SOURCES,
            log_out=sys.stderr if args.verbose else None,
            progress=progress,
        )
    except (LiveStackError, FileNotFoundError) as err:
        print(f"eval live-push: {err}", file=sys.stderr)
        return 1
    doc = result.to_json()
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "live_push.json").write_text(json.dumps(doc, indent=2) + "\n")
    if args.json:
        print(json.dumps(doc))
    else:
        live, ref, cmp_ = result.live, result.lockstep_sweep, result.comparison
        print(
            f"live (realtime stack):  {live['success_rate']} ({live['n_recovered']} of "
            f"{live['n']} recovered, {live['n_fell']} fell; 95% {live['wilson95']})"
        )
        print(
            f"lockstep sweep at {plan.force_n:g} N: {ref['success_rate']} ({ref['n_recovered']} "
            f"of {ref['n']}; 95% {ref['wilson95']}) from {ref['source']}"
        )
        print(
            f"difference {cmp_['live_minus_lockstep']}, Fisher p = {cmp_['fisher_p_two_sided']}, "
            f"same CRD model: {cmp_['same_model']}"
        )
    return 0 if result.live["n"] > 0 else 1
