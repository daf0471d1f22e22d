"""What every written checkpoint gets after its weights, and the ensemble of trained models.

:func:`finish_checkpoint` adds the held-out test metrics and the MPC calibration (measured on
the training split, services/crd/calibrate.py) to a checkpoint's metadata; ``thrustwalk train``
and ``thrustwalk ensemble`` both end with it, so a single network and an ensemble are measured
the same way. No torch here: an ensemble is built from trained files.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path

import msgspec
import numpy as np

from services.crd.calibrate import calibrate_split, load_windowed_episodes
from services.crd.checkpoint import Checkpoint, CheckpointError, load_checkpoint
from services.crd.dataset import target_window_ticks
from services.crd.ensemble import ensemble_checkpoint, open_inference
from services.crd.episodes import Episode, Split, select
from services.crd.evaluate import evaluate
from shared.config.crd import CrdDataConfig
from shared.config.stack import StackConfig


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
