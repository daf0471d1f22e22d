"""What every written checkpoint gets after its weights, and the ensemble of trained models.

:func:`finish_checkpoint` adds the held-out test metrics and the MPC calibration (measured on
the training split, thrustwalk/learn/calibrate.py) to a checkpoint's metadata; ``thrustwalk train``
and ``thrustwalk ensemble`` both end with it, so a single network and an ensemble are measured
the same way. No torch here: an ensemble is built from trained files.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TypeVar

import msgspec
import numpy as np
from msgspec import UNSET, UnsetType

from services.crd.model import open_inference
from shared.config.crd import CrdDataConfig
from shared.config.stack import StackConfig
from shared.crd_checkpoint import Checkpoint, CheckpointError, load_checkpoint
from shared.crd_meta import (
    CheckpointMeta,
    EnsembleConfig,
    EnsembleMeta,
    EvalMetrics,
    NetworkMeta,
)
from thrustwalk.learn.calibrate import calibrate_split, load_windowed_episodes
from thrustwalk.learn.dataset import target_window_ticks
from thrustwalk.learn.episodes import Episode, Split, select
from thrustwalk.learn.residual_error import evaluate

_T = TypeVar("_T")


def finish_checkpoint(
    ckpt: Checkpoint, episodes: Sequence[Episode], split: Split, cfg: StackConfig
) -> None:
    """Set ``test_metrics`` (the test split) and ``mpc`` (the training split) of ``ckpt.meta``."""
    test_s = select(episodes, split.test)
    test = evaluate(open_inference(ckpt), test_s, cfg.rates.control_per_mpc)
    inference = open_inference(ckpt, dtype=np.float64)
    ckpt.meta = msgspec.structs.replace(
        ckpt.meta,
        test_metrics=msgspec.convert(test, EvalMetrics),
        mpc=calibrate_split(inference, episodes, set(split.train), cfg),
    )


def recorded_split(meta: CheckpointMeta, episodes: Sequence[Episode], where: str) -> Split:
    """The split ``meta`` records, checked against ``episodes`` by name and content hash."""
    if not meta.data:
        raise CheckpointError(f"{where}: records no data split")
    roles = meta.data.split
    have = {e.name: e.sha256 for e in episodes}
    for role, recs in (("train", roles.train), ("val", roles.val), ("test", roles.test)):
        for rec in recs:
            if have.get(rec.name) != rec.sha256:
                raise CheckpointError(
                    f"{where}: its {role} episode {rec.name} is not in the data (or differs): "
                    "give the --data the members were trained on"
                )
    return Split(*(tuple(r.name for r in recs) for recs in (roles.train, roles.val, roles.test)))


def _recorded_data_config(meta: EnsembleMeta) -> dict[str, object]:
    """The members' ``crd.data`` as this code reads it. A field added after they were trained
    takes its default, which is always the behaviour they ran with (``crd.data.fallen``)."""
    try:
        data = msgspec.convert(msgspec.to_builtins(meta.config.data), CrdDataConfig)
    except msgspec.ValidationError as exc:
        raise CheckpointError(f"the members' crd.data settings do not load here: {exc}") from exc
    builtins: dict[str, object] = msgspec.to_builtins(data)
    return builtins


def _check_target(meta: EnsembleMeta, cfg: StackConfig) -> None:
    """Refuse to measure an ensemble against a target other than its members' (``crd.data``
    and the target window of ``cfg``): its test metrics and MPC calibration would be of another
    target."""
    data_cfg = msgspec.to_builtins(cfg.crd.data)
    recorded = _recorded_data_config(meta)
    if recorded != data_cfg:
        differ = sorted(k for k in data_cfg if recorded.get(k) != data_cfg[k])
        raise CheckpointError(
            f"the members were trained with other crd.data settings ({', '.join(differ)}): "
            "give the same --set overrides as their training"
        )
    window = target_window_ticks(cfg)
    if meta.target_window_ticks != window:
        raise CheckpointError(
            f"the members' target window is {meta.target_window_ticks} ticks, this "
            f"config's {window}: give the rates and mpc.dt_s they were trained with"
        )


def build_ensemble(members: Sequence[Path], data_dir: Path, cfg: StackConfig) -> Checkpoint:
    """The ensemble of the trained checkpoints ``members``, finished on their common split."""
    ckpts = [load_checkpoint(p) for p in members]
    meta = msgspec.structs.replace(
        ensemble_meta(ckpts), member_paths=tuple(str(p) for p in members)
    )
    _check_target(meta, cfg)
    episodes = load_windowed_episodes(data_dir, cfg)
    split = recorded_split(meta, episodes, str(members[0]))
    ens = Checkpoint({}, meta, tuple(ckpts))
    finish_checkpoint(ens, episodes, split, cfg)
    return ens


def _same(
    members: Sequence[NetworkMeta], what: str, get: Callable[[NetworkMeta], _T | UnsetType]
) -> _T:
    """The members' common ``get(meta)`` (``what`` names it); CheckpointError when they differ
    or it is missing."""
    values = [get(m) for m in members]
    first = values[0]
    if isinstance(first, UnsetType) or any(v != first for v in values[1:]):
        raise CheckpointError(
            f"ensemble members must share one data set, split and target definition (their "
            f"{what} differ or is missing): train every member on the same --data "
            "with the same split seed and crd.data settings"
        )
    return first


def ensemble_meta(members: Sequence[Checkpoint]) -> EnsembleMeta:
    """The metadata of the ensemble of trained single-network ``members`` (same data and split).

    It carries the members' shared ``data`` block (so tools that read the split keep working),
    their shared target definition (``config.data``, ``nominal``, ``target_window_ticks``: the
    crd service and ``eval offline`` read them) and a ``model_id`` from the member count, the
    data hash and the members' ids; :func:`finish_checkpoint` adds ``test_metrics`` and the MPC
    calibration (``thrustwalk ensemble`` does).
    """
    if not members:
        raise CheckpointError("an ensemble needs at least one member")
    metas = []
    for m in members:
        if m.members or not isinstance(m.meta, NetworkMeta):
            raise CheckpointError("an ensemble member must be a single network, not an ensemble")
        metas.append(m.meta)
    data = metas[0].data
    data_hash = _same(metas, "data.hash", lambda m: m.data.hash if m.data else UNSET)
    _same(metas, "data.split", lambda m: m.data.split if m.data else UNSET)
    assert data, "_same refuses a member without a data block"
    digest = hashlib.sha256("\n".join(m.model_id for m in members).encode()).hexdigest()
    return EnsembleMeta(
        model_id=f"ens{len(members)}-{data_hash[:8]}-{digest[:6]}",
        data=data,
        member_ids=tuple(m.model_id for m in members),
        # what the residual is relative to: the crd service and eval offline read these
        config=EnsembleConfig(
            data=_same(metas, "config.data", lambda m: m.config.data if m.config else UNSET)
        ),
        nominal=_same(metas, "nominal", lambda m: m.nominal),
        target_window_ticks=_same(metas, "target_window_ticks", lambda m: m.target_window_ticks),
    )


def ensemble_checkpoint(members: Sequence[Checkpoint]) -> Checkpoint:
    """One ensemble checkpoint of trained single-network ``members`` (:func:`ensemble_meta`)."""
    return Checkpoint({}, ensemble_meta(members), tuple(members))
