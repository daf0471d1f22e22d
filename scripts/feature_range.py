"""Where a CRD checkpoint's training inputs lie: the basis of ``mpc.crd.trust_z``.

For every sample of the checkpoint's TRAINING split (the episode names its metadata records,
read from ``data_dir``) this computes ``CrdInference.feature_z``, the largest |z-score| over
the four legs' features, and prints its percentiles and which feature sets the maximum.
The trust region is then fixed from these numbers alone (never from an evaluation result):
whole trust up to the training split's 99th percentile, none at twice that (the candidate
chosen among off, p99 and p99.9 by validation pushes; configs/mpc/default.yaml).

    .venv/bin/python scripts/feature_range.py models/crd_default.npz data/crd/train_x2
"""

from __future__ import annotations

import sys
from collections import Counter
from pathlib import Path

import numpy as np

from services.crd.checkpoint import load_checkpoint
from services.crd.core import load_robot
from services.crd.episodes import load_episodes
from services.crd.infer import CrdInference
from shared.config import load_stack
from shared.features import FEATURE_NAMES


def main(checkpoint: Path, data_dir: Path) -> None:
    """Print the percentiles of the per-sample feature z over the training split."""
    ckpt = load_checkpoint(checkpoint)
    train = {e["name"] for e in ckpt.meta["data"]["split"]["train"]}
    inf = CrdInference(ckpt, dtype=np.float64)
    cfg = load_stack()
    model, params = load_robot(cfg)
    eps = load_episodes(data_dir, model, params, cfg.crd.data, cfg.rates.control_dt_s)
    used = [e for e in eps if e.name in train]
    feats = np.concatenate([e.samples.features for e in used])
    scores = np.abs(np.stack([inf.feature_z_scores(f) for f in feats]))  # (N, 4, features)
    z = scores.max(axis=(1, 2))  # = inf.feature_z per sample
    slot = scores.max(axis=1).argmax(axis=1)
    print(
        f"{len(z)} samples from {len(used)} of the {len(train)} training episodes ({ckpt.model_id})"
    )
    for q in (50.0, 90.0, 99.0, 99.9, 99.99, 100.0):
        print(f"  p{q:g}: {np.percentile(z, q):.2f}")
    top = Counter(FEATURE_NAMES[i] for i in slot[z > np.percentile(z, 99.0)]).most_common(5)
    print("  max-z feature above p99:", ", ".join(f"{n} {c}" for n, c in top))
    p99 = float(np.percentile(z, 99.0))
    print(f"trust_z: [{p99:.2f}, {2.0 * p99:.2f}]")


if __name__ == "__main__":
    main(Path(sys.argv[1]), Path(sys.argv[2]))
