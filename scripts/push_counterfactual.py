"""Which part of a push trial does the learned term decide? Counterfactuals on sweep trials.

Reruns sweep trials in process (``thrustwalk.experiments.inproc.Chain``, the sweep's own chain)
for the nominal MPC, the CRD MPC, and the CRD MPC with its learned term switched off inside
one time window: before the onset, during the push, after it, throughout. Switching off marks
the prediction as far outside the training data (``feature_z_max``), so the MPC falls back to
its nominal model through its normal path, with no reset. Prints, per run, the fall time (or
None) and the largest |roll| after the onset.

    .venv/bin/python scripts/push_counterfactual.py 30 -y:1 -y:2 -x:0 +y:0

Arguments: the force [N], then DIRECTION:SEED pairs (the sweep's onset for that seed).
"""

from __future__ import annotations

import math
import sys
from typing import Any, cast

import msgspec

from shared.config.stack import CONFIGS_DIR
from shared.messages import CrdPrediction, RobotState
from thrustwalk.experiments.common import gait_period_s
from thrustwalk.experiments.grid import PushTrial, onset_s
from thrustwalk.experiments.inproc import Chain
from thrustwalk.experiments.protocol import Direction, PushProtocol, load_protocol

FALL_TILT_RAD = 1.0  # |roll| or |pitch| beyond this counts as a fall
_OUTSIDE = 1e9  # feature z-score far beyond any trust region: the nominal model is used


class Gated:
    """The CRD predictor, its answers marked untrusted while ``off[0] <= t < off[1]``."""

    def __init__(self, inner: Any, off: tuple[float, float]) -> None:
        self.inner = inner
        self.off = off

    def predict(self, state: RobotState) -> CrdPrediction:
        """The inner prediction, or the same one marked out of the trust region."""
        pred = cast(CrdPrediction, self.inner.predict(state))
        if self.off[0] <= state.t_s < self.off[1]:
            return msgspec.structs.replace(pred, feature_z_max=_OUTSIDE)
        return pred


def run(trial: PushTrial, off: tuple[float, float]) -> tuple[float | None, float]:
    """(fall time [s] or None, max |roll| after the onset [deg]) of one trial."""
    chain = Chain(trial.spec("push").load(), trial.controller)
    if chain.crd is not None:
        chain.crd = Gated(chain.crd, off)
    state, max_roll_deg, fell = chain.state, 0.0, None
    while state.t_s < trial.episode_s:
        state = chain.step(state)
        roll, pitch = state.base_rpy_rad[0], state.base_rpy_rad[1]
        if state.t_s > trial.onset_s:
            max_roll_deg = max(max_roll_deg, abs(math.degrees(roll)))
        if max(abs(roll), abs(pitch)) > FALL_TILT_RAD:
            fell = round(state.t_s, 2)
            break
    chain.close()
    return fell, round(max_roll_deg, 1)


def main(force_n: float, cases: list[str]) -> None:
    """Print the six runs of each DIRECTION:SEED case."""
    protocol = load_protocol(PushProtocol, "push")
    period_s = gait_period_s(protocol.scenario, (), CONFIGS_DIR)
    for case in cases:
        direction, seed_text = case.split(":")
        seed = int(seed_text)
        t0 = onset_s(protocol, seed, period_s)
        t1 = t0 + protocol.duration_s
        nominal, crd = (
            PushTrial(
                controller=controller,
                force_n=force_n,
                direction=cast(Direction, direction),
                seed=seed,
                onset_s=t0,
                duration_s=protocol.duration_s,
                window_s=protocol.window_s,
            )
            for controller in ("nominal", "crd")
        )
        runs = {
            "nominal": run(nominal, (0.0, 0.0)),
            "crd": run(crd, (0.0, 0.0)),
            "off before onset": run(crd, (0.0, t0)),
            "off during push": run(crd, (t0, t1)),
            "off after push": run(crd, (t1, math.inf)),
            "off throughout": run(crd, (0.0, math.inf)),
        }
        print(f"{force_n:g} N {direction} seed {seed} (onset {t0} s): {runs}", flush=True)


if __name__ == "__main__":
    main(float(sys.argv[1]), sys.argv[2:])
