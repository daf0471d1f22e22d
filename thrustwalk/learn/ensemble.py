"""What every written checkpoint gets after its weights, and the ensemble of trained models.

:func:`finish_checkpoint` adds the held-out test metrics and the MPC calibration (measured on
the training split, thrustwalk/learn/calibrate.py) to a checkpoint's metadata; ``thrustwalk train``
and ``thrustwalk ensemble`` both end with it, so a single network and an ensemble are measured
the same way. No torch here: an ensemble is built from trained files.
"""

from __future__ import annotations

import dataclasses
import hashlib
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import msgspec
import numpy as np

from services.crd.model import open_inference
from shared.config.crd import CrdDataConfig
from shared.config.stack import StackConfig
from shared.crd_checkpoint import Checkpoint, CheckpointError, load_checkpoint
from thrustwalk.learn.calibrate import calibrate_split, load_windowed_episodes
from thrustwalk.learn.dataset import target_window_ticks
from thrustwalk.learn.episodes import Episode, Split, select
from thrustwalk.learn.residual_error import evaluate


def finish_checkpoint(
    ckpt: Checkpoint, episodes: Sequence[Episode], split: Split, cfg: StackConfig
) -> None:
    """Add ``test_metrics`` (the test split) and ``mpc`` (the training split) to ``ckpt.meta``."""
    test_s = select(episodes, split.test)
    ckpt.meta["test_metrics"] = evaluate(open_inference(ckpt), test_s, cfg.rates.control_per_mpc)
    inference = open_inference(ckpt, dtype=np.float64)
    ckpt.meta["mpc"] = dataclasses.asdict(
        calibrate_split(inference, episodes, set(split.train), cfg)
    )


def recorded_split(ckpt: Checkpoint, episodes: Sequence[Episode], where: str) -> Split:
    """The split ``ckpt`` was trained on, checked against ``episodes`` by name and content hash."""
    roles = ckpt.meta["data"]["split"]
    have = {e.name: e.sha256 for e in episodes}
    for role in ("train", "val", "test"):
        for rec in roles[role]:
            if have.get(rec["name"]) != rec["sha256"]:
                raise CheckpointError(
                    f"{where}: its {role} episode {rec['name']} is not in the data (or differs): "
                    "give the --data the members were trained on"
                )
    return Split(*(tuple(r["name"] for r in roles[role]) for role in ("train", "val", "test")))


def _recorded_data_config(ens: Checkpoint) -> dict[str, object]:
    """The members' ``crd.data`` as this code reads it. A field added after they were trained
    takes its default, which is always the behaviour they ran with (``crd.data.fallen``)."""
    try:
        data = msgspec.convert(ens.meta["config"]["data"], CrdDataConfig)
    except msgspec.ValidationError as exc:
        raise CheckpointError(f"the members' crd.data settings do not load here: {exc}") from exc
    builtins: dict[str, object] = msgspec.to_builtins(data)
    return builtins


def _check_target(ens: Checkpoint, cfg: StackConfig) -> None:
    """Refuse to measure ``ens`` against a target other than its members' (``crd.data`` and the
    target window of ``cfg``): its test metrics and MPC calibration would be of another target."""
    data_cfg = msgspec.to_builtins(cfg.crd.data)
    recorded = _recorded_data_config(ens)
    if recorded != data_cfg:
        differ = sorted(k for k in data_cfg if recorded.get(k) != data_cfg[k])
        raise CheckpointError(
            f"the members were trained with other crd.data settings ({', '.join(differ)}): "
            "give the same --set overrides as their training"
        )
    window = target_window_ticks(cfg)
    if ens.meta["target_window_ticks"] != window:
        raise CheckpointError(
            f"the members' target window is {ens.meta['target_window_ticks']} ticks, this "
            f"config's {window}: give the rates and mpc.dt_s they were trained with"
        )


def build_ensemble(members: Sequence[Path], data_dir: Path, cfg: StackConfig) -> Checkpoint:
    """The ensemble of the trained checkpoints ``members``, finished on their common split."""
    ckpts = [load_checkpoint(p) for p in members]
    ens = ensemble_checkpoint(ckpts)
    ens.meta["member_paths"] = [str(p) for p in members]
    _check_target(ens, cfg)
    episodes = load_windowed_episodes(data_dir, cfg)
    split = recorded_split(ens, episodes, str(members[0]))
    finish_checkpoint(ens, episodes, split, cfg)
    return ens


def _same(members: Sequence[Checkpoint], *path: str) -> Any:
    """The members' common ``meta[path[0]][path[1]]…``; CheckpointError when they differ."""
    values = []
    for m in members:
        v: Any = m.meta
        for key in path:
            v = v.get(key) if isinstance(v, dict) else None
        values.append(v)
    if values[0] is None or any(v != values[0] for v in values[1:]):
        raise CheckpointError(
            f"ensemble members must share one data set, split and target definition (their "
            f"{'.'.join(path)} differ or is missing): train every member on the same --data "
            "with the same split seed and crd.data settings"
        )
    return values[0]


def ensemble_checkpoint(members: Sequence[Checkpoint]) -> Checkpoint:
    """One ensemble checkpoint of trained single-network ``members`` (same data and split).

    Its metadata carries the members' shared ``data`` block (so tools that read the split keep
    working), their shared target definition (``config.data``, ``nominal``,
    ``target_window_ticks``: the crd service and ``eval offline`` read them) and a ``model_id`` from the member count, the data hash and the members' ids; the caller adds
    ``test_metrics`` and the MPC calibration (``thrustwalk ensemble`` does).
    """
    if not members:
        raise CheckpointError("an ensemble needs at least one member")
    if any(m.members for m in members):
        raise CheckpointError("an ensemble member must be a single network, not an ensemble")
    data_hash = str(_same(members, "data", "hash"))
    _same(members, "data", "split")
    digest = hashlib.sha256("\n".join(m.model_id for m in members).encode()).hexdigest()
    meta: dict[str, Any] = {
        "model_id": f"ens{len(members)}-{data_hash[:8]}-{digest[:6]}",
        "data": dict(members[0].meta["data"]),
        "member_ids": [m.model_id for m in members],
        # what the residual is relative to: the crd service and eval offline read these
        "config": {"data": _same(members, "config", "data")},
        "nominal": _same(members, "nominal"),
        "target_window_ticks": _same(members, "target_window_ticks"),
    }
    return Checkpoint({}, meta, tuple(members))
