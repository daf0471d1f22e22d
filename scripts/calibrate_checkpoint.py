"""Store the MPC calibration in a checkpoint made before ``thrustwalk train`` stored it.

Measures the trust region and the residual's memory on the checkpoint's own TRAINING split
(the episode names its metadata records, read from ``data_dir``; thrustwalk/learn/calibrate.py)
and writes them to its metadata's ``mpc``, weights and the rest of the metadata unchanged.
Then ``mpc.crd.trust_z: checkpoint`` and ``mpc.crd.residual_time_constant_s: checkpoint`` work
with it.

    .venv/bin/python scripts/calibrate_checkpoint.py models/crd_default.npz data/crd/train_l
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import msgspec
import numpy as np

from services.crd.model import open_inference
from shared.config import load_stack
from shared.crd_checkpoint import load_checkpoint, save_checkpoint
from thrustwalk.learn.calibrate import calibrate_split, load_windowed_episodes


def main(checkpoint: Path, data_dir: Path) -> None:
    """Measure, store and print the checkpoint's MPC calibration."""
    ckpt = load_checkpoint(checkpoint)
    if not ckpt.meta.data:
        raise SystemExit(f"{checkpoint} records no data split")
    train = {e.name for e in ckpt.meta.data.split.train}
    cfg = load_stack()
    eps = load_windowed_episodes(data_dir, cfg)
    found = {e.name for e in eps} & train
    if found != train:
        raise SystemExit(f"{data_dir} holds {len(found)} of the {len(train)} training episodes")
    inference = open_inference(ckpt, dtype=np.float64)
    mpc = calibrate_split(inference, eps, train, cfg)
    ckpt.meta = msgspec.structs.replace(ckpt.meta, mpc=mpc)
    save_checkpoint(checkpoint, ckpt)
    shown = {"trust_z": mpc.trust_z, "residual_time_constant_s": mpc.residual_time_constant_s}
    print(f"{checkpoint} ({ckpt.model_id}): {json.dumps(shown)}")


if __name__ == "__main__":
    main(Path(sys.argv[1]), Path(sys.argv[2]))
