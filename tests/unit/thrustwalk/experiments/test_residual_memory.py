"""``eval residual-memory``: the target's autocorrelation and τ, on the training split only."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from shared.config import load_stack
from tests.unit.thrustwalk.experiments.episodes import episode
from thrustwalk.cli.main import main
from thrustwalk.experiments.residual_memory import report_lines, residual_memory
from thrustwalk.learn.dataset import target_window_ticks
from thrustwalk.learn.episodes import split_episodes

PHI = 0.9  # per control tick


def _ar1(n: int, rng: np.random.Generator) -> np.ndarray:
    r = np.zeros((n, 3))
    noise = rng.normal(size=(n, 3))
    for k in range(1, n):
        r[k] = PHI * r[k - 1] + noise[k]
    return r


def test_memory_is_the_training_episodes_and_tau_follows_their_decay() -> None:
    cfg = load_stack()
    rng = np.random.default_rng(0)
    names = [f"episode_{i:04d}" for i in range(6)]
    split = split_episodes(
        [episode(n, target=np.zeros((10, 3))) for n in names],
        cfg.crd.train.split,
        cfg.crd.train.split_seed,
    )
    # training episodes: AR(1); held-out ones: loud white noise that would flatten the pooled
    # autocorrelation if they were counted
    eps = [
        episode(
            n,
            target=_ar1(20_000, rng) if n in split.train else 100.0 * rng.normal(size=(20_000, 3)),
        )
        for n in names
    ]
    res = residual_memory(eps, cfg)
    step = target_window_ticks(cfg)  # control ticks per MPC step (a lag of 1)
    assert res.train_episodes == len(split.train) == 4
    assert res.autocorrelation.shape == (cfg.mpc.horizon_steps + 1, 3)
    expected = PHI ** (step * np.arange(cfg.mpc.horizon_steps + 1))
    np.testing.assert_allclose(res.autocorrelation[:, 0], expected, atol=0.03)
    tau = -cfg.mpc.dt_s / math.log(PHI**step)  # the exponential with that per-step decay
    assert res.tau_s == pytest.approx(tau, rel=0.05)
    lines = report_lines(res)
    assert lines[0] == "4 training episodes; lag j (x 10 ms): corr roll pitch yaw"
    assert lines[1] == "   0  +1.000 +1.000 +1.000"
    assert lines[-1] == f"best exponential fit to roll: tau = {res.tau_s:.4f} s"


def test_a_missing_data_directory_is_a_clear_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["eval", "residual-memory", str(tmp_path / "absent")]) == 2
    assert "does not exist" in capsys.readouterr().err
