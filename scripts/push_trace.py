"""Trace one sweep trial every 20 ms: roll, thrusts, contacts, and what the CRD MPC is told.

Reruns a sweep trial in process (``thrustwalk.experiments.inproc.Chain``, the sweep's own chain)
for the nominal and the CRD MPC, from 0.1 s before the push onset to 1 s after it (or a
fall), and prints per line: time, roll [deg], body x rate [rad/s], applied thrust per prop
[N], contacts (FL FR RL RR, 1 = in contact), the nominal model's roll row of M [rad/s² per N]
and, for CRD, the feature z-score, the learned J's roll row and the residual [rad/s²].

    .venv/bin/python scripts/push_trace.py 40 -y:0
    .venv/bin/python scripts/push_trace.py 40 -y:0 crd.checkpoint=/tmp/other.npz

Arguments: the force [N], one DIRECTION:SEED (the sweep's onset for that seed), then any
KEY=VALUE stack overrides (as ``--set``), for both controllers.
"""

from __future__ import annotations

import math
import sys
from typing import Any, cast

import numpy as np

from shared.config.stack import CONFIGS_DIR
from shared.messages import CrdPrediction, RobotState
from thrustwalk.experiments.common import gait_period_s
from thrustwalk.experiments.grid import PushTrial, trial
from thrustwalk.experiments.inproc import Chain
from thrustwalk.experiments.protocol import Direction, PushProtocol, load_protocol

FALL_TILT_RAD = 1.0  # as scripts/push_counterfactual.py
EVERY_TICKS = 10  # 20 ms at the 500 Hz control rate


class Remembering:
    """The CRD predictor; keeps its latest answer for the trace."""

    def __init__(self, inner: Any) -> None:
        self.inner = inner
        self.last: CrdPrediction | None = None

    def predict(self, state: RobotState) -> CrdPrediction:
        """The inner prediction, remembered."""
        self.last = cast(CrdPrediction, self.inner.predict(state))
        return self.last


def line(chain: Chain, state: RobotState, crd: Remembering | None) -> str:
    """One trace line for ``state``."""
    assert chain.mpc is not None
    m_roll = chain.mpc.acc_per_thrust(state, "nominal")[0]
    contacts = "".join("1" if c else "0" for c in state.foot_contact or ())
    text = (
        f"t {state.t_s:.2f} roll {math.degrees(state.base_rpy_rad[0]):6.1f} "
        f"rate {state.base_ang_vel_rad_s[0]:6.2f} f {np.round(state.thrust_n, 1)} c {contacts} "
        f"M {np.round(m_roll, 2)}"
    )
    if crd is not None and crd.last is not None:
        jac = np.asarray(crd.last.residual_thrust_jacobian).reshape(3, 4)[0]
        text += (
            f" z {crd.last.feature_z_max:5.1f} J {np.round(jac, 2)}"
            f" res {np.round(crd.last.residual_ang_acc_rad_s2, 1)}"
        )
    return text


def trace(trial: PushTrial, extra: tuple[str, ...]) -> None:
    """Print the trace of one trial, with ``extra`` stack overrides."""
    chain = Chain(trial.spec("push", extra).load(), trial.controller)
    crd = Remembering(chain.crd) if chain.crd is not None else None
    if crd is not None:
        chain.crd = crd
    state = chain.state
    print(f"== {trial.controller} {trial.force_n:g} N {trial.direction} onset {trial.onset_s} s")
    while state.t_s < min(trial.onset_s + 1.0, trial.episode_s):
        state = chain.step(state)
        if state.t_s > trial.onset_s - 0.1 and state.tick % EVERY_TICKS == 0:
            print(line(chain, state, crd), flush=True)
        if max(abs(state.base_rpy_rad[0]), abs(state.base_rpy_rad[1])) > FALL_TILT_RAD:
            print(f"fell at {state.t_s:.3f} s")
            break
    chain.close()


def main(force_n: float, case: str, extra: tuple[str, ...]) -> None:
    """Trace the nominal, then the CRD MPC on one DIRECTION:SEED trial."""
    protocol = load_protocol(PushProtocol, "push")
    direction, seed_text = case.split(":")
    period_s = gait_period_s(protocol.scenario, (), CONFIGS_DIR)
    for controller in ("nominal", "crd"):
        trace(
            trial(
                protocol,
                controller=controller,
                force_n=force_n,
                direction=cast(Direction, direction),
                seed=int(seed_text),
                gait_period_s=period_s,
            ),
            extra,
        )


if __name__ == "__main__":
    main(float(sys.argv[1]), sys.argv[2], tuple(sys.argv[3:]))
