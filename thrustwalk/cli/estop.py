"""``thrustwalk estop [--release] [--reason TEXT] [--robot NAME]``: the e-stop from any shell.

Publishes ``control/estop`` to engage or ``control/estop/release`` to release (as the
dashboard's E-STOP button does; the plant, the gait and the MPC all take both) and prints what
the plant then reports in its health: the e-stop engaged, ramping to its pose, holding it; or
released, returning to the stand pose, and off once the controllers' commands are applied
again. The request is repeated until the plant's report
shows it (a fresh session may miss the first one). Exit 0 once the plant confirms, 1 if it
does not within ``--timeout``.
"""

from __future__ import annotations

import argparse
import queue
import time

import zenoh

from shared.args import add_config_args, load_from_args
from shared.bus import Bus
from shared.config.zenoh_auth import CredentialsError
from shared.estop import ESTOP_PHASES, EStopPhase
from shared.messages import EStop, Health
from shared.topics import HEALTH, estop_topic

#: Where a request ends: engaged and holding the pose, or released and back to the
#: controllers' commands (or waiting for them in two reports in a row: a stack without
#: controllers never sends any).
_DONE = {True: EStopPhase.HOLDING, False: EStopPhase.OFF}
_RESEND_S = 1.5  # three health periods without a confirming report


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``--release``, ``--reason``, the robot, the timeout and the config arguments."""
    add_config_args(parser)
    parser.add_argument("--release", action="store_true", help="release the e-stop")
    parser.add_argument("--reason", default="command line", help="who and why, for the logs")
    parser.add_argument("--robot", default=None, help="robot name (default: the config's)")
    parser.add_argument("--timeout", type=float, default=5.0, help="seconds to wait for the plant")


def plant_phase(msg: Health) -> tuple[bool, EStopPhase] | None:
    """(engaged, phase) from a plant's Health (None: not a plant's report)."""
    engaged, index = msg.extra.get("estop_engaged"), msg.extra.get("estop_phase")
    if engaged is None or index is None or not 0 <= int(index) < len(ESTOP_PHASES):
        return None
    return engaged > 0.5, ESTOP_PHASES[int(index)]


def describe(msg: Health) -> str:
    """One line for a plant's report."""
    return f"{msg.service}: {msg.status}{': ' + msg.detail if msg.detail else ''}"


def run(args: argparse.Namespace) -> int:
    """Send the request, print the plant's reports until it confirms or the timeout."""
    cfg = load_from_args(args)
    robot = args.robot or cfg.robot
    engage = not args.release
    request = EStop(engaged=engage, reason=args.reason)
    what = "engage" if engage else "release"
    reports: queue.Queue[Health] = queue.Queue()
    confirmed = False
    try:
        with Bus.open(cfg.zenoh.as_operator(), robot) as bus:
            bus.subscribe(HEALTH, reports.put, service="*")
            pub = bus.publisher(estop_topic(engage))
            print(f"e-stop: {what} sent to {robot}", flush=True)
            deadline = time.monotonic() + args.timeout
            sent_at = -_RESEND_S
            last, previous = "", EStopPhase.OFF
            while time.monotonic() < deadline:
                if time.monotonic() - sent_at >= _RESEND_S:
                    pub.put(request)
                    sent_at = time.monotonic()
                try:
                    msg = reports.get(timeout=0.1)
                except queue.Empty:
                    continue
                seen = plant_phase(msg)
                if seen is None or seen[0] != engage:
                    continue  # another service, or a report from before the request took
                confirmed = True
                line = describe(msg)
                if line != last:
                    print(line, flush=True)
                    last = line
                waiting = seen[1] is EStopPhase.WAITING and previous is EStopPhase.WAITING
                if seen[1] is _DONE[engage] or waiting:
                    return 0
                previous = seen[1]
    except zenoh.ZError as err:
        print(
            f"estop: cannot reach the Zenoh router at {cfg.zenoh.router_endpoint} (or it "
            f"refused user {cfg.zenoh.operator_user!r}, docs/security.md): {err}"
        )
        return 1
    except CredentialsError as err:
        print(f"estop: {err}")
        return 1
    if confirmed:
        print(f"estop: the plant took the {what}, not settled within {args.timeout} s")
        return 0
    print(f"estop: no plant on {robot} reported the {what} within {args.timeout} s")
    return 1
