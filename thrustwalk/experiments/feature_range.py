"""Where a CRD checkpoint's training inputs lie: the basis of its trust region ``mpc.crd.trust_z``.

The MPC uses the learned residual whole while a tick's largest feature |z-score| (against the
model's training split, ``CrdPrediction.feature_z_max``) is below the training split's 99th
percentile, and fades it out by twice that: a network answers outside its training data at its
own risk. This audits that region on a data directory: for every sample of the checkpoint's
TRAINING split (the episode names its metadata records) it takes the largest |z| over the four
legs' features (thrustwalk/learn/calibrate.py ``max_feature_z``, what ``thrustwalk train``
stores in ``meta["mpc"]``), its percentiles, which features set the maximum in the top 1 %,
and the trust region ``trust_region`` derives, so a stored region can be checked, or measured
for a checkpoint made before it was stored.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from services.crd.model import CrdModel, open_inference
from shared.config.stack import StackConfig
from shared.crd_checkpoint import load_checkpoint
from shared.features import FEATURE_NAMES
from thrustwalk.learn.calibrate import (
    Z_PERCENTILES,
    load_windowed_episodes,
    max_feature_z,
    trust_region,
)
from thrustwalk.learn.episodes import Episode

TOP_FEATURES = 5


@dataclass(frozen=True)
class FeatureRange:
    """The per-sample max |z| of a training split, summarised."""

    model_id: str
    samples: int
    episodes_found: int
    episodes_in_split: int
    percentiles: dict[float, float]  # q -> the q-th percentile of the per-sample max |z|
    top_features: list[tuple[str, int]]  # the feature of the max |z|, above p99: name, samples
    trust_z: tuple[float, float]


def feature_range(
    inference: CrdModel, episodes: Sequence[Episode], train: set[str], model_id: str
) -> FeatureRange:
    """Measure on the episodes named in ``train``; ValueError when none is there."""
    used = [e for e in episodes if e.name in train]
    if not used:
        raise ValueError(f"none of the {len(train)} training episodes of {model_id} is in the data")
    features = np.concatenate([e.samples.features for e in used])
    z = max_feature_z(inference, features)
    above = z > np.percentile(z, 99.0)
    scores = np.abs(inference.feature_z_scores(features[above]))  # (n, 4 legs, F)
    slots = scores.max(axis=1).argmax(axis=1)
    top = Counter(FEATURE_NAMES[i] for i in slots).most_common(TOP_FEATURES)
    return FeatureRange(
        model_id=model_id,
        samples=len(z),
        episodes_found=len(used),
        episodes_in_split=len(train),
        percentiles={q: float(np.percentile(z, q)) for q in Z_PERCENTILES},
        top_features=top,
        trust_z=trust_region(z),
    )


def measure(checkpoint: Path, data_dir: Path, cfg: StackConfig) -> FeatureRange:
    """:func:`feature_range` of ``checkpoint`` on its training episodes in ``data_dir``."""
    ckpt = load_checkpoint(checkpoint)
    if not ckpt.meta.data:
        raise ValueError(f"{checkpoint} records no training split (meta data.split)")
    train = {e.name for e in ckpt.meta.data.split.train}
    inference = open_inference(ckpt, dtype=np.float64)
    episodes = load_windowed_episodes(data_dir, cfg)  # the rows calibrate_split reads
    return feature_range(inference, episodes, train, ckpt.model_id)


def report_lines(res: FeatureRange) -> list[str]:
    """Counts, percentiles, the features behind the top 1 %, the trust region."""
    return [
        f"{res.samples} samples from {res.episodes_found} of the {res.episodes_in_split} "
        f"training episodes ({res.model_id})",
        *(f"  p{q:g}: {v:.2f}" for q, v in res.percentiles.items()),
        "  max-z feature above p99: " + ", ".join(f"{n} {c}" for n, c in res.top_features),
        f"trust_z: [{res.trust_z[0]:.2f}, {res.trust_z[1]:.2f}]",
    ]
