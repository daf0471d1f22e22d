"""``thrustwalk train`` end to end: episodes -> split -> training -> test metrics -> checkpoint.

The checkpoint's metadata records everything needed to reproduce and audit the model: the
config (net, train, data), the feature layout version, the data directory and hash, every
episode's content hash per split role, the normalisation, the result of early stopping, the
held-out test metrics, the command line, and the MPC's two model-specific numbers measured on
the training split (``meta["mpc"]``, services/crd/calibrate.py).
"""

from __future__ import annotations

import dataclasses
import platform
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import msgspec
import numpy as np
import torch

from services.crd.calibrate import calibrate_split
from services.crd.checkpoint import (
    Checkpoint,
    load_checkpoint,
    save_checkpoint,
    weights_digest,
)
from services.crd.core import load_robot
from services.crd.dataset import target_window_ticks
from services.crd.episodes import Episode, Split, data_hash, load_episodes, select, split_episodes
from services.crd.evaluate import evaluate
from services.crd.infer import CrdInference
from services.crd.network import network_arrays, network_from_checkpoint
from services.crd.train import train_network
from shared.config.stack import StackConfig
from shared.features import FEATURE_LAYOUT_VERSION, FEATURE_NAMES

G = 9.81


@dataclass
class FitResult:
    """What ``train`` prints."""

    checkpoint: Path
    meta: dict[str, Any]


def _split_meta(episodes: list[Episode], split: Split) -> dict[str, list[dict[str, Any]]]:
    by_name = {e.name: e for e in episodes}
    return {
        role: [
            {"name": n, "sha256": by_name[n].sha256, "gait": by_name[n].gait}
            for n in getattr(split, role)
        ]
        for role in ("train", "val", "test")
    }


def fit(
    cfg: StackConfig,
    data_dir: Path,
    out: Path,
    *,
    init: Path | None = None,
    freeze_contact: bool = False,
    on_episode: Callable[[str], None] | None = None,
    on_epoch: Callable[[dict[str, float]], None] | None = None,
) -> FitResult:
    """Train on ``data_dir`` with ``cfg.crd`` and write the checkpoint to ``out``."""
    if freeze_contact and init is None:
        raise ValueError("--freeze-contact fine-tunes a trained model: give it with --init FILE")
    model, params = load_robot(cfg)
    crd = cfg.crd
    dt = cfg.rates.control_dt_s
    window = target_window_ticks(cfg)
    episodes = load_episodes(
        data_dir, model, params, crd.data, dt, window_ticks=window, progress=on_episode
    )
    split = split_episodes(episodes, crd.train.split, crd.train.split_seed)
    train_s, val_s = select(episodes, split.train), select(episodes, split.val)
    test_s = select(episodes, split.test)
    init_ckpt: Checkpoint | None = load_checkpoint(init) if init is not None else None
    init_net = network_from_checkpoint(init_ckpt) if init_ckpt is not None else None
    force_scale = params.total_mass_kg * G / 4.0
    result, scale = train_network(
        train_s,
        val_s,
        cfg=crd.train,
        net_cfg=crd.net,
        force_scale_n=force_scale,
        init=init_net,
        freeze_contact=freeze_contact,
        on_epoch=on_epoch,
    )
    net = result.net
    dhash = data_hash(episodes)
    meta: dict[str, Any] = {
        "feature_layout_version": FEATURE_LAYOUT_VERSION,
        "feature_names": list(FEATURE_NAMES),
        "net": {"hidden": list(net.hidden), "sharing": net.sharing},
        "force_scale_n": float(net.force_scale),
        "target_scale_rad_s2": [float(v) for v in scale],
        "nominal": {"rotor_drag": crd.data.nominal_rotor_drag},
        "target_window_ticks": window,
        "control_dt_s": dt,
        "config": {
            "net": msgspec.to_builtins(crd.net),
            "train": msgspec.to_builtins(crd.train),
            "data": msgspec.to_builtins(crd.data),
        },
        "data": {
            "dir": str(data_dir),
            "hash": dhash,
            "n_episodes": len(episodes),
            "n_samples": {"train": len(train_s), "val": len(val_s), "test": len(test_s)},
            "split": _split_meta(episodes, split),
        },
        "init": None if init_ckpt is None else {"path": str(init), "model_id": init_ckpt.model_id},
        "freeze_contact": freeze_contact,
        "result": {
            "best_epoch": result.best_epoch,
            "best_val_loss": result.best_val,
            "epochs_run": len(result.history),
            "stopped_early": result.stopped_early,
        },
        "history": result.history,
        "versions": {
            "python": platform.python_version(),
            "torch": torch.__version__,
            "numpy": np.__version__,
        },
        "command": ["thrustwalk", *sys.argv[1:]],
    }
    arrays = network_arrays(net)
    meta["model_id"] = f"crd-{dhash[:8]}-s{crd.train.seed}-{weights_digest(arrays)[:6]}"
    ckpt = Checkpoint(arrays, meta)
    meta["test_metrics"] = evaluate(CrdInference(ckpt), test_s, cfg.rates.control_per_mpc)
    inference = CrdInference(ckpt, dtype=np.float64)
    meta["mpc"] = dataclasses.asdict(calibrate_split(inference, episodes, set(split.train), cfg))
    save_checkpoint(out, ckpt)
    return FitResult(out, meta)
