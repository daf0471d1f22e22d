"""Synthetic learning-pipeline episodes (no recording) for the audit tests."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from shared.features import N_FEATURES
from thrustwalk.learn.dataset import Samples
from thrustwalk.learn.episodes import Episode


def episode(
    name: str,
    *,
    target: npt.NDArray[np.float64] | None = None,
    features: npt.NDArray[np.float64] | None = None,
    gait: str = "trot",
) -> Episode:
    """An episode whose residual target is ``target`` (N, 3) and features ``features``."""
    n = len(target) if target is not None else len(features)  # type: ignore[arg-type]
    samples = Samples(
        tick=np.arange(n, dtype=np.int64),
        t_s=np.arange(n, dtype=np.float64) * 0.002,
        features=features if features is not None else np.zeros((n, 4, N_FEATURES)),
        lever_m=np.zeros((n, 4, 3)),
        inertia_inv=np.tile(np.eye(3), (n, 1, 1)),
        ang_acc_true=target if target is not None else np.zeros((n, 3)),
        ang_acc_nominal=np.zeros((n, 3)),
        contact=None,
        force_body_n=None,
    )
    return Episode(name, "0" * 64, {"gait": gait}, samples)
