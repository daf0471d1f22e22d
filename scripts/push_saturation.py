"""How much of a push the props spend at their limit, per force, for the nominal and CRD MPC.

Reruns sweep trials in process (``thrustwalk.experiments.inproc.Chain``, the sweep's own chain)
through the push window and prints, per force and controller over the given directions and
seeds: the share of control ticks in the window with some prop at ≥ 95 % of f_max, the share
with both props of the side that holds the push up (the two with the largest thrust) at that
limit, and the mean summed thrust [N]: how much of the push leaves the MPC anything to choose.

    .venv/bin/python scripts/push_saturation.py 20,30,40 +y,-y 0,1,2,3,4
"""

from __future__ import annotations

import sys
from typing import cast

import numpy as np

from shared.config.stack import CONFIGS_DIR
from thrustwalk.experiments.common import gait_period_s
from thrustwalk.experiments.grid import trial
from thrustwalk.experiments.inproc import Chain
from thrustwalk.experiments.protocol import Controller, Direction, PushProtocol, load_protocol

LIMIT_FRACTION = 0.95
CONTROLLERS: tuple[Controller, ...] = ("nominal", "crd")


def window_thrusts(
    protocol: PushProtocol,
    period_s: float,
    *,
    force_n: float,
    direction: Direction,
    seed: int,
    controller: Controller,
) -> tuple[np.ndarray, float]:
    """Applied thrust per prop [N], one row per control tick inside the push window; f_max [N]."""
    case = trial(
        protocol,
        controller=controller,
        force_n=force_n,
        direction=direction,
        seed=seed,
        gait_period_s=period_s,
    )
    chain = Chain(case.spec("push").load(), case.controller)
    assert chain.mpc is not None, "the nominal and CRD chains have an MPC"
    f_max_n = float(chain.mpc.mpc.f_max_n)
    state, rows = chain.state, []
    end_s = case.onset_s + protocol.duration_s
    while state.t_s < end_s:
        state = chain.step(state)
        if state.t_s >= case.onset_s:
            rows.append(np.asarray(state.thrust_n, dtype=float))
    chain.close()
    return np.array(rows), f_max_n


def main(forces: list[float], directions: list[Direction], seeds: list[int]) -> None:
    """Print the saturation table."""
    protocol = load_protocol(PushProtocol, "push")
    period_s = gait_period_s(protocol.scenario, (), CONFIGS_DIR)
    print(f"{'force':>6} {'controller':>10} {'any prop':>9} {'two props':>9} {'sum [N]':>8}")
    for force_n in forces:
        for controller in CONTROLLERS:
            runs = [
                window_thrusts(
                    protocol, period_s, force_n=force_n, direction=d, seed=s, controller=controller
                )
                for d in directions
                for s in seeds
            ]
            thrusts = np.concatenate([rows for rows, _ in runs])
            limit_n = LIMIT_FRACTION * runs[0][1]
            top_two = np.sort(thrusts, axis=1)[:, -2:]
            print(
                f"{force_n:>6g} {controller:>10} {np.mean(thrusts.max(axis=1) >= limit_n):>9.2f} "
                f"{np.mean(top_two.min(axis=1) >= limit_n):>9.2f} "
                f"{thrusts.sum(axis=1).mean():>8.1f}",
                flush=True,
            )


if __name__ == "__main__":
    main(
        [float(f) for f in sys.argv[1].split(",")],
        [cast(Direction, d) for d in sys.argv[2].split(",")],
        [int(s) for s in sys.argv[3].split(",")],
    )
