"""``thrustwalk push --force FX,FY,FZ --duration S [--robot NAME]``: push the robot from a shell.

The same request the dashboard's Push button sends (``disturbance/push_request``); the plant
answers accepted or refused, and this prints the answer. Exit 1 on refusal or no answer.
"""

from __future__ import annotations

import argparse
import uuid

import msgspec
import zenoh

from shared.args import add_config_args, load_from_args
from shared.bus import Bus
from shared.config.zenoh_auth import CredentialsError
from shared.messages import Push
from shared.topics import PUSH_REQUEST


def parse_force(text: str) -> tuple[float, float, float]:
    """``"0,15,0"`` -> (0.0, 15.0, 0.0)."""
    parts = [p.strip() for p in text.split(",")]
    if len(parts) != 3:
        raise argparse.ArgumentTypeError("--force takes three comma-separated numbers: FX,FY,FZ")
    try:
        fx, fy, fz = (float(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--force: not numbers: {text!r}") from None
    return fx, fy, fz


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``push`` takes the force (world frame, N), duration, optional start, robot and timeout."""
    add_config_args(parser)
    parser.add_argument(
        "--force", type=parse_force, required=True, metavar="FX,FY,FZ", help="N, world frame"
    )
    parser.add_argument("--duration", type=float, required=True, metavar="S", help="seconds")
    parser.add_argument(
        "--start", type=float, default=None, metavar="T", help="sim time to start (default: now)"
    )
    parser.add_argument("--robot", default=None, help="robot name (default: the config's)")
    parser.add_argument("--timeout", type=float, default=3.0, help="seconds to wait for the answer")


def run(args: argparse.Namespace) -> int:
    """Send the push, print the plant's answer."""
    cfg = load_from_args(args)
    robot = args.robot or cfg.robot
    try:  # through the decoder, which checks the field constraints the constructor does not
        push = msgspec.json.decode(
            msgspec.json.encode(
                Push(
                    force_world_n=args.force,
                    duration_s=args.duration,
                    start_s=args.start,
                    push_id=f"cli-{uuid.uuid4().hex[:8]}",
                )
            ),
            type=Push,
        )
    except (ValueError, msgspec.ValidationError) as err:
        print(f"push: invalid push: {err}")
        return 1
    try:
        with Bus.open(cfg.zenoh.as_operator(), robot) as bus:
            ack = bus.request(PUSH_REQUEST, push, timeout_s=args.timeout)
    except (TimeoutError, RuntimeError) as err:
        print(f"push: {err}")
        return 1
    except zenoh.ZError as err:
        print(
            f"push: cannot reach the Zenoh router at {cfg.zenoh.router_endpoint} (or it "
            f"refused user {cfg.zenoh.operator_user!r}, docs/security.md): {err}"
        )
        return 1
    except CredentialsError as err:
        print(f"push: {err}")
        return 1
    fx, fy, fz = push.force_world_n
    what = f"({fx:g}, {fy:g}, {fz:g}) N for {push.duration_s:g} s on {robot}"
    if ack.accepted:
        print(f"accepted {ack.push_id}: {what}, starting at sim time {ack.start_s:.3f} s")
        return 0
    print(f"refused {ack.push_id}: {what}: {ack.reason}")
    return 1
