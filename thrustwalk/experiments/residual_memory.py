"""How long the CRD target (ω̇_true − ω̇_nominal, mean over one MPC step) stays predictable.

The MPC weights the learned residual by exp(−j Δt / τ) at prediction step j
(``mpc.crd.residual_time_constant_s``). τ must come from the TRAINING data, never from an
evaluation: this audits it on a data directory. It splits the episodes as training does
(``crd.train.split``, ``split_seed``; thrustwalk/learn/episodes.py), pools the autocorrelation
of each axis of the target over the training episodes at lags of j MPC steps, and fits τ to
roll, with the functions ``thrustwalk train`` uses to store τ in a checkpoint's
``meta["mpc"]`` (thrustwalk/learn/calibrate.py). The target depends on the nominal model it
is taken against (``crd.data.moment_reference``), and so does its memory: config overrides
change it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from shared.config.stack import StackConfig
from thrustwalk.learn.calibrate import (
    fit_time_constant,
    load_windowed_episodes,
    residual_autocorrelation,
)
from thrustwalk.learn.dataset import target_window_ticks
from thrustwalk.learn.episodes import Episode, split_episodes

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class ResidualMemory:
    """The autocorrelations at MPC-step lags and the τ fitted to roll."""

    train_episodes: int
    dt_s: float  # one MPC step (a lag of 1)
    autocorrelation: FloatArray  # (H + 1, 3): lag j, roll pitch yaw
    tau_s: float


def residual_memory(episodes: Sequence[Episode], cfg: StackConfig) -> ResidualMemory:
    """Measure on the training split of ``episodes`` (loaded with ``cfg``'s target window)."""
    split = split_episodes(episodes, cfg.crd.train.split, cfg.crd.train.split_seed)
    names = set(split.train)
    train = [e for e in episodes if e.name in names]
    corr = residual_autocorrelation(
        [e.samples.target for e in train], target_window_ticks(cfg), cfg.mpc.horizon_steps
    )
    dt = cfg.mpc.dt_s
    return ResidualMemory(len(train), dt, corr, fit_time_constant(corr[:, 0], dt))


def measure(data_dir: Path, cfg: StackConfig) -> ResidualMemory:
    """:func:`residual_memory` of the episodes of ``data_dir``, loaded as training loads them."""
    return residual_memory(load_windowed_episodes(data_dir, cfg), cfg)


def report_lines(res: ResidualMemory) -> list[str]:
    """One line per lag, then τ."""
    lines = [
        f"{res.train_episodes} training episodes; lag j (x {res.dt_s * 1e3:.0f} ms): "
        "corr roll pitch yaw"
    ]
    lines += [
        f"  {j:2d}  {r:+.3f} {p:+.3f} {y:+.3f}" for j, (r, p, y) in enumerate(res.autocorrelation)
    ]
    lines.append(f"best exponential fit to roll: tau = {res.tau_s:.4f} s")
    return lines
