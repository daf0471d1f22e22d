"""``thrustwalk arm {arm,disarm} [--reason TEXT] [config args]``: the thrusters, on hardware.

Asks the hardware plant to arm or disarm the thrusters (queryable ``control/arm``) as a client
of the router logged in as ``zenoh.operator_user``, and prints its answer; exit code 0 if the
plant ends up as asked.
"""

from __future__ import annotations

import argparse
import sys
import time

import zenoh

from shared.args import add_config_args, load_from_args, setup_logging
from shared.bus import Bus
from shared.config.zenoh_auth import CredentialsError
from shared.messages import ArmRequest
from shared.topics import ARM


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``action`` (arm | disarm), ``--reason``, ``--timeout`` and the config arguments."""
    parser.add_argument("action", choices=("arm", "disarm"))
    parser.add_argument("--reason", default="command line")
    parser.add_argument("--timeout", type=float, default=5.0, help="seconds to wait")
    add_config_args(parser)


def run(args: argparse.Namespace) -> int:
    """Send one ArmRequest and print the ArmReply."""
    setup_logging(args.log_level, "arm")
    cfg = load_from_args(args)
    want = args.action == "arm"
    deadline = time.monotonic() + args.timeout
    while True:  # a fresh session may not reach the plant yet: retry, on a new session too
        try:
            with Bus.open(cfg.zenoh.as_operator(), cfg.robot) as bus:
                reply = bus.request(ARM, ArmRequest(arm=want, reason=args.reason), 1.0)
            break
        except (zenoh.ZError, CredentialsError) as err:
            print(
                f"{args.action}: cannot reach the Zenoh router at {cfg.zenoh.router_endpoint} "
                f"(or it refused user {cfg.zenoh.operator_user!r}, docs/security.md): {err}",
                file=sys.stderr,
            )
            return 1
        except TimeoutError as err:
            if time.monotonic() > deadline:
                print(f"{args.action}: {err}", file=sys.stderr)
                return 1
        except RuntimeError as err:
            print(f"{args.action}: {err}", file=sys.stderr)
            return 1
    state = "ARMED" if reply.armed else "disarmed"
    print(f"{state}{': ' + reply.reason if reply.reason else ''}")
    return 0 if reply.armed == want else 1
