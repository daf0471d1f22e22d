"""How long the CRD target (ω̇_true − ω̇_nominal, mean over one MPC step) stays predictable.

The MPC holds (or decays) the residual over its horizon (``mpc.crd.residual_time_constant_s``).
That choice should come from the TRAINING data, not from the evaluation scenarios: this prints
the autocorrelation of each axis of the target at lags of j MPC steps, pooled over the training
split's episodes, and the τ that thrustwalk/learn/calibrate.py fits to roll (``thrustwalk train``
stores the same in the checkpoint's ``meta["mpc"]``).

    .venv/bin/python scripts/residual_memory.py data/crd/train_l
    .venv/bin/python scripts/residual_memory.py data/crd/train_l crd.data.moment_reference=com

Extra arguments are config overrides (as ``--set``): the target depends on the nominal model it
is taken against, and so does its memory (support 5.1 ms, free body 12.8 ms on train_x2).
"""

from __future__ import annotations

import sys
from pathlib import Path

from shared.config import load_stack
from thrustwalk.learn.calibrate import (
    fit_time_constant,
    load_windowed_episodes,
    residual_autocorrelation,
)
from thrustwalk.learn.dataset import target_window_ticks
from thrustwalk.learn.episodes import split_episodes


def main(data_dir: Path, overrides: list[str]) -> None:
    """Print per-axis autocorrelations at MPC-step lags and the fitted τ for roll."""
    cfg = load_stack(overrides)
    eps = load_windowed_episodes(data_dir, cfg)
    split = split_episodes(eps, cfg.crd.train.split, cfg.crd.train.split_seed)
    train = [e for e in eps if e.name in set(split.train)]
    corr = residual_autocorrelation(
        [e.samples.target for e in train], target_window_ticks(cfg), cfg.mpc.horizon_steps
    )
    dt = cfg.mpc.dt_s
    print(f"{len(train)} training episodes; lag j (x {dt * 1e3:.0f} ms): corr roll pitch yaw")
    for j, (r, p, y) in enumerate(corr):
        print(f"  {j:2d}  {r:+.3f} {p:+.3f} {y:+.3f}")
    print(f"best exponential fit to roll: tau = {fit_time_constant(corr[:, 0], dt):.4f} s")


if __name__ == "__main__":
    main(Path(sys.argv[1]), sys.argv[2:])
