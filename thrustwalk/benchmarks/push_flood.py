"""What a flood of pushes costs the plant: the sim process alone in lockstep (nothing due, so
it steps as fast as it can), each round once quiet and once while another process publishes
``--flood`` pushes on ``disturbance/push`` as fast as it can. Rounds alternate quiet / flood in
one run (``--rounds``), so both see the same machine.

Per round: ``rtf`` (sim seconds per wall second, from the states' arrival times), the plant's
step cost per tick (``step_us``: p50/p99 of its Health's handler statistics, the last 2000
ticks), pushes sent and the plant's counts of the ones it refused or dropped. The flood runs in a
process of its own (a thread here would compete with the receiving side for this process's
GIL, not with the plant); on 2 cores it still takes CPU from the plant, so a difference in
``rtf`` bounds what the plant pays, it does not isolate it.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import threading
import time
from typing import Any

import msgspec

from shared.bus import Bus
from shared.config import load_stack
from shared.config.zenoh import ZenohConfig
from shared.launcher import ProcessGroup, free_port, wait_for_tcp
from shared.messages import Health, Push, RobotState
from shared.topics import HEALTH, PUSH, STATE

_ROBOT = "bench_flood"


def _flood(endpoint: str, n: int, go: Any, done: Any) -> None:
    """Publish ``n`` pushes once ``go`` is set: up to 74 N (some above the limit), 1 ms each,
    every other one at the next tick, the rest scheduled 3 ms apart over the next 60 s (none
    overlaps another, so only the flood bounds refuse them)."""
    with Bus.open(ZenohConfig(router_endpoint=endpoint), _ROBOT) as bus:
        pub = bus.publisher(PUSH)
        go.wait(60.0)
        for i in range(n):
            force = (0.0, float(5 + i % 70), 0.0)
            start = None if i % 2 else 0.5 + 0.003 * (i // 2)
            pub.put(Push(force_world_n=force, duration_s=0.001, start_s=start, push_id=f"f{i}"))
        done.set()


def _round(endpoint: str, duration_s: float, flood: int) -> dict[str, Any]:
    arrivals: list[tuple[float, int]] = []
    last_health: list[Health] = []
    lock = threading.Lock()
    decode_state = msgspec.json.Decoder(RobotState).decode
    decode_health = msgspec.json.Decoder(Health).decode
    group = ProcessGroup(out=None)
    ctx = mp.get_context("spawn")
    go, done = ctx.Event(), ctx.Event()
    flooder = ctx.Process(target=_flood, args=(endpoint, flood, go, done)) if flood else None
    try:
        with Bus.open(ZenohConfig(router_endpoint=endpoint), _ROBOT) as bus:

            def on_state(_key: str, payload: bytes) -> None:
                with lock:
                    arrivals.append((time.monotonic(), decode_state(payload).tick))
                go.set()

            def on_health(_key: str, payload: bytes) -> None:
                with lock:
                    last_health[:] = [decode_health(payload)]

            bus.subscribe_raw(STATE.key(_ROBOT), on_state)
            bus.subscribe_raw(HEALTH.key(_ROBOT, service="sim"), on_health)
            if flooder is not None:
                flooder.start()
            sets = [
                f"zenoh.router_endpoint={endpoint}",
                f"robot={_ROBOT}",
                "services=[]",
                f"scenario.duration_s={duration_s}",
                "sim.settle_s=0.2",
            ]
            child = group.start_service("sim", [a for s in sets for a in ("--set", s)])
            rc = child.proc.wait(timeout=120.0 + 20 * duration_s)
            if rc != 0:
                raise RuntimeError("sim failed:\n" + "\n".join(child.tail))
            time.sleep(0.2)
    finally:
        group.stop()
        if flooder is not None:
            flooder.join(30.0)
    with lock:
        (t0, k0), (t1, k1) = arrivals[0], arrivals[-1]
        health = last_health[0] if last_health else None
    rtf = (k1 - k0) * load_stack().rates.control_dt_s / max(t1 - t0, 1e-9)
    out: dict[str, Any] = {"rtf": round(rtf, 3), "ticks": k1 - k0, "pushes_sent": flood}
    out["flood_done_before_the_end"] = bool(done.is_set()) if flood else None
    if health is not None:
        out["step_us"] = {"p50": health.handler_us_p50, "p99": health.handler_us_p99, "n": 2000}
        out["push_drops"] = {k: v for k, v in health.drops.items() if k.startswith("disturbance")}
        out["health"] = health.status
    return out


def bench_push_flood(args: argparse.Namespace) -> dict[str, Any]:
    """``push_flood``: quiet and flooded rounds, alternating (see the module docstring)."""
    rounds = int(getattr(args, "rounds", 2) or 2)
    flood = int(getattr(args, "flood", 20_000) or 20_000)
    duration_s = 6.0
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    group = ProcessGroup(out=None)
    quiet: list[dict[str, Any]] = []
    flooded: list[dict[str, Any]] = []
    try:
        group.start_service("router", ["--set", f"zenoh.router_endpoint={endpoint}"])
        wait_for_tcp(endpoint, 30.0)
        for _ in range(rounds):
            quiet.append(_round(endpoint, duration_s, 0))
            flooded.append(_round(endpoint, duration_s, flood))
    finally:
        group.stop()
    return {"push_flood": {"duration_s": duration_s, "quiet": quiet, "flood": flooded}}
