"""What the simulator costs: one physics step in-process, and the sim process's lockstep RTF.

* ``sim_step_us``: one ``Plant.step`` with ONE physics step per control tick (rates 1000/1000),
  i.e. command application (servo torques, thrust forces) + ``stepSimulation`` + the full
  RobotState readout with ground truth; comparable to REFERENCE.md's PyBullet A1 figure.
* ``sim_tick_us``: one control tick at the configured rates (``physics_per_control`` steps).
* ``lockstep_rtf``: the sim as its own process on a private router, lockstep with nothing due
  (no controllers), publishing every state: simulated seconds per wall second.
"""

from __future__ import annotations

import argparse
import threading
import time
from typing import Any

import msgspec
import numpy as np

from shared.bus import Bus
from shared.config import load_stack
from shared.config.zenoh import ZenohConfig
from shared.launcher import ProcessGroup, free_port, wait_for_tcp
from shared.messages import RobotState
from shared.stats import percentiles_us
from shared.topics import STATE

_ROBOT = "bench_sim"


def _step_times(overrides: list[str], n: int) -> list[float]:
    from services.sim.plant import Plant  # noqa: PLC0415 (pybullet only when this bench runs)

    plant = Plant(load_stack(["sim.settle_s=0.1", *overrides]))
    try:
        speed = np.full(4, 150.0)  # ~1.2 N per prop: the force path runs every step
        out: list[float] = []
        for k in range(n + 50):
            target = plant.stand_rad + 0.05 * np.sin(0.01 * k)
            t0 = time.perf_counter()
            plant.step(target, speed)
            if k >= 50:
                out.append(time.perf_counter() - t0)
        return out
    finally:
        plant.close()


def lockstep_rtf(duration_s: float = 4.0) -> dict[str, float]:
    """Run the sim process alone in lockstep for ``duration_s`` of sim time; measure its RTF."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    group = ProcessGroup(out=None)
    arrivals: list[tuple[float, int]] = []
    lock = threading.Lock()
    decode = msgspec.json.Decoder(RobotState).decode
    try:
        group.start_service("router", ["--set", f"zenoh.router_endpoint={endpoint}"])
        wait_for_tcp(endpoint, 30.0)
        with Bus.open(ZenohConfig(router_endpoint=endpoint), _ROBOT) as bus:

            def on_state(_key: str, payload: bytes) -> None:
                with lock:
                    arrivals.append((time.monotonic(), decode(payload).tick))

            bus.subscribe_raw(STATE.key(_ROBOT), on_state)
            sets = [
                f"zenoh.router_endpoint={endpoint}",
                f"robot={_ROBOT}",
                "services=[]",
                f"scenario.duration_s={duration_s}",
            ]
            argv = [a for s in sets for a in ("--set", s)]
            child = group.start_service("sim", argv)
            rc = child.proc.wait(timeout=120.0 + 20 * duration_s)
            if rc != 0:
                raise RuntimeError("sim failed:\n" + "\n".join(child.tail))
            time.sleep(0.2)
    finally:
        group.stop()
    with lock:
        (t0, k0), (t1, k1) = arrivals[0], arrivals[-1]
    cfg = load_stack()
    rtf = (k1 - k0) * cfg.rates.control_dt_s / max(t1 - t0, 1e-9)
    return {"rtf": round(rtf, 2), "ticks": float(k1 - k0), "received": float(len(arrivals))}


def bench_sim(args: argparse.Namespace) -> dict[str, Any]:
    """``sim_step_us``, ``sim_tick_us`` (p50/p99) and ``lockstep_rtf``."""
    one_step = ["rates.physics_hz=1000", "rates.control_hz=1000", "rates.mpc_hz=100"]
    return {
        "sim_step_us": percentiles_us(_step_times(one_step, args.n)),
        "sim_tick_us": percentiles_us(_step_times([], args.n)),
        "lockstep_rtf": lockstep_rtf(),
    }


def bench_sim_tick(args: argparse.Namespace) -> dict[str, Any]:
    """``sim_tick_us`` alone: one control tick at the configured rates (its physics steps and
    the readout), as the sim process runs it."""
    cfg = load_stack()
    return {
        "sim_tick_us": {
            **percentiles_us(_step_times([], args.n)),
            "n": int(args.n),
            "physics_steps": cfg.rates.physics_per_control,
        }
    }
