"""How long the CRD target (ω̇_true − ω̇_nominal, mean over one MPC step) stays predictable.

The MPC holds (or decays) the residual over its horizon (``mpc.crd.residual_time_constant_s``).
That choice should come from the TRAINING data, not from the evaluation scenarios: this prints
the autocorrelation of each axis of the target at lags of j MPC steps, pooled over the training
split's episodes, and the time constant τ of the exponential e^{-jΔt/τ} that fits the roll
curve best (least squares over j = 1..H).

    .venv/bin/python scripts/residual_memory.py data/crd/train_x2
    .venv/bin/python scripts/residual_memory.py data/crd/train_x2 crd.data.moment_reference=com

Extra arguments are config overrides (as ``--set``): the target depends on the nominal model it
is taken against, and so does its memory (support 5.1 ms, free body 12.8 ms on train_x2).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from services.crd.core import load_robot
from services.crd.dataset import target_window_ticks
from services.crd.episodes import load_episodes, split_episodes
from shared.config import load_stack


def main(data_dir: Path, overrides: list[str]) -> None:
    """Print per-axis autocorrelations at MPC-step lags and the fitted τ for roll."""
    cfg = load_stack(overrides)
    model, params = load_robot(cfg)
    window = target_window_ticks(cfg)
    eps = load_episodes(
        data_dir, model, params, cfg.crd.data, cfg.rates.control_dt_s, window_ticks=window
    )
    split = split_episodes(eps, cfg.crd.train.split, cfg.crd.train.split_seed)
    train = [e for e in eps if e.name in set(split.train)]
    h, step = cfg.mpc.horizon_steps, window
    corr = np.zeros((h + 1, 3))
    for j in range(h + 1):
        a, b = [], []
        for e in train:
            r = e.samples.target
            lag = j * step
            if len(r) > lag:
                a.append(r[: len(r) - lag])
                b.append(r[lag:])
        x, y = np.concatenate(a), np.concatenate(b)
        x, y = x - x.mean(0), y - y.mean(0)
        corr[j] = (x * y).mean(0) / np.sqrt((x * x).mean(0) * (y * y).mean(0))
    dt = cfg.mpc.dt_s
    taus = np.geomspace(0.002, 1.0, 400)
    lags = np.arange(1, h + 1) * dt
    err = [float(((np.exp(-lags / t) - corr[1:, 0]) ** 2).sum()) for t in taus]
    print(f"{len(train)} training episodes; lag j (x {dt * 1e3:.0f} ms): corr roll pitch yaw")
    for j in range(h + 1):
        print(f"  {j:2d}  {corr[j, 0]:+.3f} {corr[j, 1]:+.3f} {corr[j, 2]:+.3f}")
    print(f"best exponential fit to roll: tau = {taus[int(np.argmin(err))]:.4f} s")


if __name__ == "__main__":
    main(Path(sys.argv[1]), sys.argv[2:])
