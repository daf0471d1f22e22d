"""``thrustwalk train`` end to end: episodes -> split -> training -> test metrics -> checkpoint.

The checkpoint's metadata records everything needed to reproduce and audit the model: the
config (net, train, data), the feature layout version, the data directory and hash, every
episode's content hash per split role, the normalisation, the result of early stopping, the
held-out test metrics, the command line, and the MPC's two model-specific numbers measured on
the training split (``mpc``, thrustwalk/learn/calibrate.py); shared/crd_meta.py types it all.
"""

from __future__ import annotations

import platform
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import msgspec
import numpy as np
import numpy.typing as npt
import torch

from shared.config.stack import StackConfig
from shared.crd_checkpoint import (
    Checkpoint,
    load_checkpoint,
    save_checkpoint,
    weights_digest,
)
from shared.crd_meta import (
    Axes3,
    CheckpointMeta,
    DataBlock,
    EnsembleResult,
    EpisodeRecord,
    InitFrom,
    NetSpec,
    NetworkMeta,
    Nominal,
    SampleCounts,
    SplitRecord,
    TrainResult,
    Versions,
    trained_config,
)
from shared.features import FEATURE_NAMES
from shared.robot import load_robot
from thrustwalk.learn.dataset import target_window_ticks
from thrustwalk.learn.ensemble import ensemble_checkpoint, finish_checkpoint
from thrustwalk.learn.episodes import (
    Episode,
    Split,
    data_hash,
    load_episodes,
    select,
    split_episodes,
)
from thrustwalk.learn.epochs import train_network
from thrustwalk.learn.network import network_arrays, network_from_checkpoint

G = 9.81


@dataclass
class FitResult:
    """What ``train`` prints."""

    checkpoint: Path
    meta: CheckpointMeta


def _split_record(episodes: list[Episode], split: Split) -> SplitRecord:
    by_name = {e.name: e for e in episodes}

    def role(names: tuple[str, ...]) -> tuple[EpisodeRecord, ...]:
        return tuple(
            EpisodeRecord(name=n, sha256=by_name[n].sha256, gait=by_name[n].gait) for n in names
        )

    return SplitRecord(train=role(split.train), val=role(split.val), test=role(split.test))


def _axes3(values: npt.NDArray[np.float64]) -> Axes3:
    roll, pitch, yaw = (float(v) for v in values)
    return roll, pitch, yaw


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
    """Train on ``data_dir`` with ``cfg.crd`` and write the checkpoint to ``out``.

    An ensemble ``init`` (services/crd/model.py) fine-tunes each member in turn, on the
    same split, and writes the ensemble of the results.
    """
    if freeze_contact and init is None:
        raise ValueError("--freeze-contact fine-tunes a trained model: give it with --init FILE")
    model, params = load_robot(cfg)
    dt = cfg.rates.control_dt_s
    window = target_window_ticks(cfg)
    episodes = load_episodes(
        data_dir, model, params, cfg.crd.data, dt, window_ticks=window, progress=on_episode
    )
    split = split_episodes(episodes, cfg.crd.train.split, cfg.crd.train.split_seed)
    init_ckpt: Checkpoint | None = load_checkpoint(init) if init is not None else None
    starts: tuple[Checkpoint | None, ...] = (None,)
    if init_ckpt is not None:
        starts = init_ckpt.members or (init_ckpt,)
    trained = [
        _fit_network(
            cfg,
            data_dir,
            episodes,
            split,
            start,
            init_path=init,
            freeze_contact=freeze_contact,
            force_scale_n=params.total_mass_kg * G / 4.0,
            on_epoch=on_epoch,
        )
        for start in starts
    ]
    ckpt = trained[0]
    if init_ckpt is not None and init_ckpt.members:
        ckpt = ensemble_checkpoint(trained)
        results = tuple(
            m.meta.result for m in trained if isinstance(m.meta, NetworkMeta) and m.meta.result
        )
        assert len(results) == len(trained), "every trained network records its result"
        ckpt.meta = msgspec.structs.replace(ckpt.meta, result=EnsembleResult(members=results))
    finish_checkpoint(ckpt, episodes, split, cfg)
    save_checkpoint(out, ckpt)
    return FitResult(out, ckpt.meta)


def _fit_network(
    cfg: StackConfig,
    data_dir: Path,
    episodes: list[Episode],
    split: Split,
    init_ckpt: Checkpoint | None,
    *,
    init_path: Path | None,
    freeze_contact: bool,
    force_scale_n: float,
    on_epoch: Callable[[dict[str, float]], None] | None,
) -> Checkpoint:
    """One network trained on ``split`` (from ``init_ckpt`` if given), with its provenance."""
    crd = cfg.crd
    train_s, val_s = select(episodes, split.train), select(episodes, split.val)
    init_net = network_from_checkpoint(init_ckpt) if init_ckpt is not None else None
    result, scale = train_network(
        train_s,
        val_s,
        cfg=crd.train,
        net_cfg=crd.net,
        force_scale_n=force_scale_n,
        init=init_net,
        freeze_contact=freeze_contact,
        on_epoch=on_epoch,
    )
    net = result.net
    dhash = data_hash(episodes)
    arrays = network_arrays(net)
    meta = NetworkMeta(
        model_id=f"crd-{dhash[:8]}-s{crd.train.seed}-{weights_digest(arrays)[:6]}",
        net=NetSpec(hidden=tuple(net.hidden), sharing=net.sharing),
        feature_names=tuple(FEATURE_NAMES),
        force_scale_n=float(net.force_scale),
        target_scale_rad_s2=_axes3(scale),
        nominal=Nominal(rotor_drag=crd.data.nominal_rotor_drag),
        target_window_ticks=target_window_ticks(cfg),
        control_dt_s=cfg.rates.control_dt_s,
        config=trained_config(crd),
        data=DataBlock(
            dir=str(data_dir),
            hash=dhash,
            n_episodes=len(episodes),
            n_samples=SampleCounts(
                train=len(train_s), val=len(val_s), test=len(select(episodes, split.test))
            ),
            split=_split_record(episodes, split),
        ),
        init=None
        if init_ckpt is None
        else InitFrom(path=str(init_path), model_id=init_ckpt.model_id),
        freeze_contact=freeze_contact,
        result=TrainResult(
            best_epoch=result.best_epoch,
            best_val_loss=result.best_val,
            epochs_run=len(result.history),
            stopped_early=result.stopped_early,
        ),
        history=tuple(result.history),
        versions=Versions(
            python=platform.python_version(), torch=str(torch.__version__), numpy=np.__version__
        ),
        command=("thrustwalk", *sys.argv[1:]),
    )
    return Checkpoint(arrays, meta)
