"""The MPC's two model-specific numbers, measured on a model's own TRAINING split.

The CRD MPC needs two settings that belong to the model, not to the controller:

* the trust region ``mpc.crd.trust_z`` (z_full, z_zero) on ``CrdPrediction.feature_z_max``:
  where the training inputs lie. Whole trust up to the 99th percentile of the training
  split's per-sample largest |z-score|, none at twice that (chosen among off, p99 and p99.9
  on validation pushes for an earlier model; configs/mpc/default.yaml says how);
* the residual's memory ``mpc.crd.residual_time_constant_s``: the τ of the exponential
  e^{-jΔt/τ} that best fits the roll autocorrelation of the training target at lags of j MPC
  steps (least squares over j = 1..H). The target is a mean over one MPC step; how long it
  stays predictable is a property of the data and the nominal model it is taken against.

``thrustwalk train`` computes both and stores them in the checkpoint (its metadata's ``mpc``,
:class:`shared.crd_meta.MpcCalibration`), so ``mpc.crd.trust_z: checkpoint`` and
``residual_time_constant_s: checkpoint`` use the numbers of the model that runs. Both come from training data only, never from an evaluation.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import numpy.typing as npt

from services.crd.model import CrdModel
from shared.config.stack import StackConfig
from shared.crd_meta import MpcCalibration
from shared.robot import load_robot
from thrustwalk.learn.dataset import target_window_ticks
from thrustwalk.learn.episodes import Episode, load_episodes

FloatArray = npt.NDArray[np.float64]
#: Percentiles of the per-sample max |z| that the calibration records (the trust region reads p99).
Z_PERCENTILES = (50.0, 90.0, 99.0, 99.9, 99.99, 100.0)
#: The candidate time constants [s] the fit searches (log-spaced).
_TAUS_S = np.geomspace(0.002, 1.0, 400)


def load_windowed_episodes(data_dir: Path, cfg: StackConfig) -> list[Episode]:
    """Every episode of ``data_dir`` as training loads it: targets over the window of ``cfg``
    (which drops each episode's last rows), so the calibration sees training's rows."""
    model, params = load_robot(cfg)
    window = target_window_ticks(cfg)
    return load_episodes(
        data_dir, model, params, cfg.crd.data, cfg.rates.control_dt_s, window_ticks=window
    )


def max_feature_z(inference: CrdModel, features: FloatArray) -> FloatArray:
    """(N,) per sample of (N, 4, F) raw features: :meth:`CrdInference.feature_z` batched (or an ensemble's)."""
    z = np.abs(inference.feature_z_scores(np.asarray(features, dtype=np.float64)))
    return np.asarray(z.max(axis=(1, 2)), dtype=np.float64)


def trust_region(z: FloatArray) -> tuple[float, float]:
    """(p99, 2 p99) of the per-sample max |z| of the training split."""
    p99 = float(np.percentile(z, 99.0))
    return p99, 2.0 * p99


def residual_autocorrelation(
    targets: Sequence[FloatArray], step_ticks: int, horizon_steps: int
) -> FloatArray:
    """(H + 1, 3) autocorrelation per axis at lags of j MPC steps, pooled over episodes.

    ``targets`` are the per-episode (N, 3) training targets at one row per control tick;
    ``step_ticks`` control ticks make one MPC step. Each lag pools the pairs (r_k, r_{k+lag})
    of every episode long enough to have one, each series centred on its own pooled mean.
    """
    corr = np.zeros((horizon_steps + 1, 3))
    for j in range(horizon_steps + 1):
        lag = j * step_ticks
        pairs = [(r[: len(r) - lag], r[lag:]) for r in targets if len(r) > lag]
        if not pairs:
            raise ValueError(f"no training episode is longer than {lag} ticks (lag {j})")
        x = np.concatenate([a for a, _ in pairs])
        y = np.concatenate([b for _, b in pairs])
        x, y = x - x.mean(0), y - y.mean(0)
        corr[j] = (x * y).mean(0) / np.sqrt((x * x).mean(0) * (y * y).mean(0))
    return corr


def fit_time_constant(corr_roll: FloatArray, dt_s: float) -> float:
    """τ [s] of e^{-jΔt/τ} closest (least squares over j = 1..H) to ``corr_roll`` (H + 1,)."""
    lags = np.arange(1, len(corr_roll)) * dt_s
    err = ((np.exp(-lags[None, :] / _TAUS_S[:, None]) - corr_roll[None, 1:]) ** 2).sum(axis=1)
    return float(_TAUS_S[int(np.argmin(err))])


def calibrate_split(
    inference: CrdModel, episodes: Sequence[Episode], train: set[str], cfg: StackConfig
) -> MpcCalibration:
    """Both numbers from the episodes named in ``train`` (loaded as
    :func:`load_windowed_episodes` does): their (N, 4, F) features and per-episode targets."""
    used = [e for e in episodes if e.name in train]
    if not used:
        raise ValueError("none of the training split's episodes is in the data")
    z = max_feature_z(inference, np.concatenate([e.samples.features for e in used]))
    corr = residual_autocorrelation(
        [e.samples.target for e in used], target_window_ticks(cfg), cfg.mpc.horizon_steps
    )
    return MpcCalibration(
        trust_z=trust_region(z),
        residual_time_constant_s=fit_time_constant(corr[:, 0], cfg.mpc.dt_s),
        feature_z_percentiles={f"p{q:g}": float(np.percentile(z, q)) for q in Z_PERCENTILES},
        residual_autocorrelation=tuple((r, p, y) for r, p, y in corr.tolist()),
    )
