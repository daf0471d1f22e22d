"""``thrustwalk echo KEY_EXPR``: print the messages on a key expression as they arrive.

Like ``ros2 topic echo``: a key relative to the robot (``state``, ``cmd/**``, ``health/*``) or an
absolute one (``thrustwalk/husky/state``). Each message is decoded with its key's type from the
key table (shared/topics.py) and printed as JSON; a key without a type, or a payload its type
refuses, is printed raw (UTF-8 where it is text, else hex), truncated to ``--max-bytes``.
``--rate`` keeps at most that many lines per second per key, so a 500 Hz state stays readable.
It listens as a client of the router, so a viewer (``--set zenoh.user=viewer``) sees what a
stack publishes.
"""

from __future__ import annotations

import argparse
import json
import sys
import threading
import time
from collections.abc import Callable
from typing import TextIO

import msgspec

from shared.args import add_config_args, load_from_args, setup_logging
from shared.bus import Bus
from shared.config import ConfigError
from shared.topics import ROOT, topic_for_key


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The key expression, rate limit, output form and when to stop."""
    add_config_args(parser)
    parser.add_argument("key_expr", help="key relative to thrustwalk/ROBOT/, or absolute")
    parser.add_argument("--rate", type=float, default=0.0, help="max lines per s per key (0: all)")
    parser.add_argument("--json", action="store_true", help="one JSON object per line")
    parser.add_argument("--count", type=int, default=0, help="stop after N lines (0: never)")
    parser.add_argument("--duration", type=float, default=0.0, help="stop after S s (0: never)")
    parser.add_argument("--max-bytes", type=int, default=512, help="raw payloads shown up to")


def absolute_key(key_expr: str, robot: str) -> str:
    """``state`` -> ``thrustwalk/ROBOT/state``; ``**`` and ``**/state`` -> every robot's
    (``thrustwalk/**``, ``thrustwalk/**/state``: the router admits nothing outside
    ``thrustwalk/``); an absolute expression is kept."""
    if key_expr.startswith(f"{ROOT}/"):
        return key_expr
    if key_expr.startswith("**"):
        return f"{ROOT}/{key_expr}"
    return f"{ROOT}/{robot}/{key_expr.lstrip('/')}"


def render(key: str, payload: bytes, max_bytes: int) -> tuple[str, object]:
    """(type name, printable value) of one sample: the typed message, or the raw payload."""
    topic = topic_for_key(key)
    if topic is not None:
        try:
            msg = msgspec.json.decode(payload, type=topic.msg_type)
            return topic.msg_type.__name__, msgspec.to_builtins(msg)
        except (msgspec.DecodeError, msgspec.ValidationError) as err:
            return f"raw ({topic.msg_type.__name__} refused it: {err})", _raw(payload, max_bytes)
    return "raw", _raw(payload, max_bytes)


def _raw(payload: bytes, max_bytes: int) -> str:
    head = payload[:max_bytes]
    more = f"... ({len(payload)} bytes)" if len(payload) > max_bytes else ""
    try:
        return head.decode("utf-8") + more
    except UnicodeDecodeError:
        return head.hex() + more


class Printer:
    """Formats, rate-limits per key and counts; called on Zenoh's threads, so it locks."""

    def __init__(self, args: argparse.Namespace, out: TextIO, done: threading.Event) -> None:
        self.args, self.out, self.done = args, out, done
        self.min_gap_s = 1.0 / args.rate if args.rate > 0 else 0.0
        self.last: dict[str, float] = {}
        self.printed = 0
        self.lock = threading.Lock()

    def __call__(self, key: str, payload: bytes) -> None:
        now = time.monotonic()
        with self.lock:
            if self.done.is_set() or now - self.last.get(key, -1e9) < self.min_gap_s:
                return
            self.last[key] = now
            kind, value = render(key, payload, self.args.max_bytes)
            if self.args.json:
                line = json.dumps({"key": key, "type": kind, "msg": value}, ensure_ascii=False)
            else:
                body = value if isinstance(value, str) else json.dumps(value, ensure_ascii=False)
                line = f"{key} [{kind}] {body}"
            print(line, file=self.out, flush=True)
            self.printed += 1
            if self.args.count and self.printed >= self.args.count:
                self.done.set()


def run(args: argparse.Namespace, out: TextIO = sys.stdout) -> int:
    """Subscribe and print until Ctrl-C, ``--count`` or ``--duration``."""
    setup_logging(args.log_level, "echo")
    try:
        cfg = load_from_args(args)
    except ConfigError as err:
        print(f"echo: {err}", file=sys.stderr)
        return 2
    done = threading.Event()
    printer: Callable[[str, bytes], None] = Printer(args, out, done)
    # a client of the router: a viewer receives through it (peers refuse viewers' links),
    # and echo dials no process of the stack
    with Bus.open(cfg.zenoh.as_client(), cfg.robot) as bus:
        bus.subscribe_raw(absolute_key(args.key_expr, cfg.robot), printer)
        deadline = time.monotonic() + args.duration if args.duration > 0 else None
        try:
            while not done.wait(0.1):
                if deadline is not None and time.monotonic() >= deadline:
                    break
        except KeyboardInterrupt:
            pass
        done.set()
    return 0
