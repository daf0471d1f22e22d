"""Where a CRD checkpoint's training inputs lie: the basis of ``mpc.crd.trust_z``.

For every sample of the checkpoint's TRAINING split (the episode names its metadata records,
read from ``data_dir``) this computes ``CrdInference.feature_z``, the largest |z-score| over
the four legs' features, and prints its percentiles, which feature sets the maximum, and the
trust region of thrustwalk/learn/calibrate.py (``thrustwalk train`` stores the same in the
checkpoint's ``mpc``; this script audits it, or measures a checkpoint made before).

    .venv/bin/python scripts/feature_range.py models/crd_default.npz data/crd/train_l
"""

from __future__ import annotations

import sys
from collections import Counter
from pathlib import Path

import numpy as np

from services.crd.model import open_inference
from shared.config import load_stack
from shared.crd_checkpoint import load_checkpoint
from shared.features import FEATURE_NAMES
from thrustwalk.learn.calibrate import Z_PERCENTILES, load_windowed_episodes, trust_region


def main(checkpoint: Path, data_dir: Path) -> None:
    """Print the percentiles of the per-sample feature z over the training split."""
    ckpt = load_checkpoint(checkpoint)
    if not ckpt.meta.data:
        raise SystemExit(f"{checkpoint} records no data split")
    train = {e.name for e in ckpt.meta.data.split.train}
    inf = open_inference(ckpt, dtype=np.float64)
    eps = load_windowed_episodes(data_dir, load_stack())  # the rows calibrate_split reads
    used = [e for e in eps if e.name in train]
    scores = np.abs(inf.feature_z_scores(np.concatenate([e.samples.features for e in used])))
    z = scores.max(axis=(1, 2))  # = calibrate.max_feature_z: (N,), the largest over legs
    slot = scores.max(axis=1).argmax(axis=1)
    print(
        f"{len(z)} samples from {len(used)} of the {len(train)} training episodes ({ckpt.model_id})"
    )
    for q in Z_PERCENTILES:
        print(f"  p{q:g}: {np.percentile(z, q):.2f}")
    top = Counter(FEATURE_NAMES[i] for i in slot[z > np.percentile(z, 99.0)]).most_common(5)
    print("  max-z feature above p99:", ", ".join(f"{n} {c}" for n, c in top))
    full, zero = trust_region(z)
    print(f"trust_z: [{full:.2f}, {zero:.2f}]")


if __name__ == "__main__":
    main(Path(sys.argv[1]), Path(sys.argv[2]))
