"""``thrustwalk replay FILE [--speed X] [--robot NAME]``: republish a recording on Zenoh.

Messages go out verbatim, on their recorded keys (the robot segment rewritten with
``--robot``), spaced by their recorded log-time deltas divided by ``--speed``, so the dashboard
(or any subscriber) sees a past run exactly like a live one. ``--wait-for SERVICE`` holds the
start until those services are alive, so the first messages are not sent to nobody.
``STATE_MPC`` (not recorded: a copy of the state on the MPC's ticks) is published again from
the states, for the config's ``rates.control_per_mpc``.
"""

from __future__ import annotations

import argparse
import fnmatch
import time
from collections.abc import Iterable, Iterator
from pathlib import Path

import msgspec
import zenoh

from shared.args import add_config_args, load_from_args
from shared.bus import Bus
from shared.launcher import wait_until
from shared.mcap_read import iter_messages
from shared.topics import ROOT, STATE, STATE_MPC


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``replay FILE`` with speed, robot rename, topic exclusion and a start condition."""
    add_config_args(parser)
    parser.add_argument("file", type=Path, help="an MCAP recording")
    parser.add_argument("--speed", type=float, default=1.0, help="time scale (2 = twice as fast)")
    parser.add_argument("--robot", default=None, help="publish as this robot (rewrites the keys)")
    parser.add_argument(
        "--exclude",
        action="append",
        default=[],
        metavar="GLOB",
        help="skip keys whose part after thrustwalk/ROBOT/ matches (e.g. 'control/*')",
    )
    parser.add_argument(
        "--wait-for",
        action="append",
        default=[],
        metavar="SERVICE",
        help="start once this service is alive (repeatable)",
    )
    parser.add_argument("--wait-timeout", type=float, default=30.0, help="seconds for --wait-for")
    parser.add_argument(
        "--truncated", action="store_true", help="play the complete part of a damaged file"
    )


def rename_robot(key: str, robot: str | None) -> str:
    """``thrustwalk/husky/state`` -> ``thrustwalk/ROBOT/state`` (other keys are unchanged)."""
    parts = key.split("/", 2)
    if robot is None or len(parts) < 3 or parts[0] != ROOT:
        return key
    return f"{ROOT}/{robot}/{parts[2]}"


def excluded(key: str, patterns: Iterable[str]) -> bool:
    """Whether the key's topic part (after ``thrustwalk/ROBOT/``) matches any glob."""
    short = key.split("/", 2)[-1]
    return any(fnmatch.fnmatchcase(short, p) for p in patterns)


def schedule(
    messages: Iterable[tuple[str, int, bytes]], speed: float
) -> Iterator[tuple[float, str, bytes]]:
    """``(offset_s, key, payload)``: when to send each message, relative to the first."""
    t0: int | None = None
    for key, t_ns, payload in messages:
        if t0 is None:
            t0 = t_ns
        yield max(0.0, (t_ns - t0) * 1e-9 / speed), key, payload


def pace(offset_s: float, start: float) -> None:
    """Sleep until ``start + offset_s`` (perf_counter); late messages go out at once."""
    left = start + offset_s - time.perf_counter()
    if left > 0:
        time.sleep(left)


class _Tick(msgspec.Struct):
    """Only the tick of a RobotState payload."""

    tick: int


def state_copy_key(key: str, payload: bytes, every_ticks: int) -> str | None:
    """The ``STATE_MPC`` key to publish a recorded ``STATE`` payload on again, or None (not a
    state, or not an MPC tick)."""
    parts = key.split("/")
    if len(parts) != 3 or parts[0] != ROOT or f"{ROOT}/{{robot}}/{parts[2]}" != STATE.template:
        return None
    if msgspec.json.decode(payload, type=_Tick).tick % every_ticks:
        return None
    return STATE_MPC.key(parts[1])


def play(bus: Bus, args: argparse.Namespace, every_ticks: int) -> tuple[int, float, float]:
    """Publish the file's messages on their schedule: (sent, elapsed s, worst lateness s)."""
    sent, lag_max = 0, 0.0
    start = time.perf_counter()
    messages = iter_messages(args.file, allow_truncated=args.truncated)
    for offset, key, payload in schedule(messages, args.speed):
        if excluded(key, args.exclude):
            continue
        copy = state_copy_key(key, payload, every_ticks)
        pace(offset, start)
        lag_max = max(lag_max, time.perf_counter() - start - offset)
        if copy is not None:
            bus.put_raw(rename_robot(copy, args.robot), payload)
        bus.put_raw(rename_robot(key, args.robot), payload)
        sent += 1
    return sent, time.perf_counter() - start, lag_max


def run(args: argparse.Namespace) -> int:
    """Replay the file; print how many messages went out and how long it took."""
    if args.speed <= 0:
        print("replay: --speed must be > 0")
        return 2
    if not args.file.is_file():
        print(f"replay: {args.file}: no such file")
        return 1
    cfg = load_from_args(args)
    robot = args.robot or cfg.robot
    try:
        with Bus.open(cfg.zenoh.as_client(), robot) as bus:
            wanted = set(args.wait_for)
            if wanted and not wait_until(
                lambda: wanted <= bus.alive_services(timeout_s=0.5), args.wait_timeout
            ):
                print(f"replay: not alive after {args.wait_timeout} s: {', '.join(sorted(wanted))}")
                return 1
            sent, elapsed, lag_max = play(bus, args, cfg.rates.control_per_mpc)
    except zenoh.ZError as err:
        print(f"replay: cannot reach the Zenoh router at {cfg.zenoh.router_endpoint}: {err}")
        return 1
    print(f"replayed {sent} messages in {elapsed:.2f} s (max lag {lag_max * 1e3:.1f} ms)")
    return 0
