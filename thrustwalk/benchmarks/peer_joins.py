"""Does a process joining a running stack ever hang in Zenoh? Joins counted per transport.

``python -m thrustwalk.benchmarks.peer_joins [--joins 300] [--set zenoh.lowlatency=true ...]``

Starts the live stack (``thrustwalk up``: realtime trot with the CRD MPC, the control chain at
its configured scheduling) with the ``--set`` overrides, then a prober process that joins it as a
service does, over and over: open a session configured like a service's (``ZenohConfig.
open_session``: peer, credentials, the gossip that makes the stack's peers dial it), declare a
liveliness token and a subscriber, ask who is alive, close. A join that takes longer than
``--deadline`` seconds in one of those steps is a hang: the prober prints where, exits, and a new
prober continues with the next join (a deadlocked Zenoh call cannot be cancelled from inside).
One JSON line: joins tried, hangs per step, the transport settings.

docs/architecture.md "Transport" has the results that decided ``zenoh.lowlatency``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import threading
import time
from collections import Counter

from shared.bus import Bus
from shared.config import StackConfig
from shared.config.stack import load_stack
from thrustwalk.benchmarks.realtime import TROT_CRD
from thrustwalk.experiments.live_stack import LiveStack

_HANG = "hang in "


def probe(robot: str, first: int, last: int, deadline_s: float, sets: list[str]) -> None:
    """Joins ``first``..``last - 1``; one line per join; ``hang in STEP`` and exit on a hang."""
    cfg: StackConfig = load_stack(["lockstep.enabled=false", *sets])
    step = {"name": "", "since": time.monotonic()}

    def watchdog() -> None:
        while True:
            time.sleep(0.2)
            if time.monotonic() - step["since"] > deadline_s:  # type: ignore[operator]
                print(f"{_HANG}{step['name']}", flush=True)
                os._exit(3)

    def at(name: str) -> None:
        step.update(name=name, since=time.monotonic())

    threading.Thread(target=watchdog, daemon=True).start()
    for i in range(first, last):
        at("open")
        bus = Bus(cfg.zenoh.open_session(), robot)
        at("declare")
        bus.declare_alive(f"probe{i}")
        bus.subscribe_raw(f"thrustwalk/{robot}/health/*", lambda _k, _p: None)
        at("query")
        bus.alive_services(0.3)
        at("close")
        bus.close()
        print(f"joined {i}", flush=True)


def run_joins(joins: int, deadline_s: float, sets: list[str]) -> dict[str, object]:
    """The stack up, ``joins`` joins by as many probers as hangs need; the counts."""
    hangs: Counter[str] = Counter()
    with LiveStack((*TROT_CRD, *sets), robot="joins") as stack:
        done = 0
        while done < joins:
            cmd = [
                sys.executable,
                "-m",
                "thrustwalk.benchmarks.peer_joins",
                "--probe",
                str(done),
                str(joins),
            ]
            cmd += ["--deadline", str(deadline_s)]
            cmd += [a for s in stack.sets for a in ("--set", s)]
            proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
            lines = proc.stdout.splitlines()
            done += sum(line.startswith("joined ") for line in lines)
            hung = [line.removeprefix(_HANG) for line in lines if line.startswith(_HANG)]
            if hung:
                hangs[hung[0]] += 1
                done += 1
            elif not lines or not lines[-1].startswith("joined "):
                raise RuntimeError(f"prober failed: {proc.stderr[-2000:]}")
        zenoh = stack.cfg.zenoh
    return {
        "joins": joins,
        "hangs": sum(hangs.values()),
        "hangs_by_step": dict(hangs),
        "lowlatency": zenoh.lowlatency,
        "peer_autoconnect": zenoh.peer_autoconnect,
        "deadline_s": deadline_s,
    }


def main(argv: list[str] | None = None) -> int:
    """Run the joins (or, with ``--probe``, be one prober)."""
    parser = argparse.ArgumentParser(prog="python -m thrustwalk.benchmarks.peer_joins")
    parser.add_argument("--joins", type=int, default=300)
    parser.add_argument("--deadline", type=float, default=10.0, help="seconds per step")
    parser.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--probe", nargs=2, type=int, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.probe:
        robot = load_stack(args.sets).robot
        probe(robot, args.probe[0], args.probe[1], args.deadline, args.sets)
        return 0
    print(json.dumps(run_joins(args.joins, args.deadline, args.sets)), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
