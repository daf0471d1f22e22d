"""How much of a push the CRD MPC's trust region leaves to the learned term, per force.

Reruns push trials in process (``thrustwalk.experiments.inproc.Chain``, the sweep's own chain)
with the CRD MPC and records, per MPC-visible control tick, the weight the trust region gives
the learned term (``mpc.crd.trust`` of the prediction's ``feature_z_max``: 1 inside the
training data, fading to 0 at the region's outer edge). Prints per force, over the given
directions and seeds, for the push window and for the half second after it: the mean weight,
the share of ticks with the term off (weight 0) and the share with it faded (weight < 1).
A trial stops at a fall (|roll| or |pitch| > 1 rad), so a falling trial counts only its ticks
before the fall.

    .venv/bin/python scripts/push_trust.py 10,20,30,40 +y,-y,+x,-x 0,1,2
    .venv/bin/python scripts/push_trust.py 30,40 +y 0,1 crd.checkpoint=/tmp/other.npz

Arguments: forces [N], directions, seeds (the push protocol's onsets for those seeds), then
any KEY=VALUE stack overrides (as ``--set``).
"""

from __future__ import annotations

import sys
from typing import cast

import numpy as np
from push_trace import Remembering  # scripts/ is on sys.path when a script runs

from shared.config.stack import CONFIGS_DIR
from thrustwalk.experiments.common import gait_period_s
from thrustwalk.experiments.grid import trial
from thrustwalk.experiments.inproc import Chain
from thrustwalk.experiments.protocol import Direction, PushProtocol, load_protocol

FALL_TILT_RAD = 1.0  # as scripts/push_counterfactual.py
AFTER_S = 0.5  # the stretch after the push window that is reported on its own


def trial_weights(
    protocol: PushProtocol,
    period_s: float,
    *,
    force_n: float,
    direction: Direction,
    seed: int,
    extra: tuple[str, ...],
) -> tuple[list[float], list[float]]:
    """Trust weights of one CRD trial: (inside the push window, in the AFTER_S after it)."""
    case = trial(
        protocol,
        controller="crd",
        force_n=force_n,
        direction=direction,
        seed=seed,
        gait_period_s=period_s,
    )
    chain = Chain(case.spec("push", extra).load(), case.controller)
    assert chain.mpc is not None
    trust = chain.mpc.cfg.mpc.crd.trust  # the loop's config: its trust region is resolved
    crd = Remembering(chain.crd)
    chain.crd = crd
    during: list[float] = []
    after: list[float] = []
    end_s = case.onset_s + protocol.duration_s
    state = chain.state
    while state.t_s < min(end_s + AFTER_S, case.episode_s):
        state = chain.step(state)
        if crd.last is not None and state.t_s >= case.onset_s:
            weight = trust(crd.last.feature_z_max)
            (during if state.t_s < end_s else after).append(weight)
        if max(abs(state.base_rpy_rad[0]), abs(state.base_rpy_rad[1])) > FALL_TILT_RAD:
            break
    chain.close()
    return during, after


def summary(weights: list[float]) -> str:
    """Mean weight, share off, share faded; '-' when there are none."""
    if not weights:
        return "      -      -      -"
    w = np.asarray(weights)
    return f"{w.mean():7.3f} {np.mean(w == 0.0):6.3f} {np.mean(w < 1.0):6.3f}"


def main(
    forces_n: list[float], directions: list[str], seeds: list[int], extra: tuple[str, ...]
) -> None:
    """Print the table, one row per force."""
    protocol = load_protocol(PushProtocol, "push")
    period_s = gait_period_s(protocol.scenario, (), CONFIGS_DIR)
    print(
        f"{'force':>6} | push window: mean    off  faded | next {AFTER_S:g} s: mean    off  faded"
    )
    for force_n in forces_n:
        during: list[float] = []
        after: list[float] = []
        for direction in directions:
            for seed in seeds:
                d, a = trial_weights(
                    protocol,
                    period_s,
                    force_n=force_n,
                    direction=cast(Direction, direction),
                    seed=seed,
                    extra=extra,
                )
                during += d
                after += a
        print(f"{force_n:6g} |       {summary(during)} |      {summary(after)}", flush=True)


if __name__ == "__main__":
    main(
        [float(f) for f in sys.argv[1].split(",")],
        sys.argv[2].split(","),
        [int(s) for s in sys.argv[3].split(",")],
        tuple(sys.argv[4:]),
    )
