"""E1 offline evaluation behind ``thrustwalk eval offline`` (see thrustwalk/cli/eval_offline.py).

Loads the checkpoint and the episodes, drops every episode whose content hash is in the
checkpoint's train or validation split, evaluates with the numpy network (services/crd/
evaluate.py), per gait too, draws the Fig. 5 plot, writes ``e1_offline.json`` and prints.

The ground truth is the one the model was trained for (``target_window_ticks`` in the
checkpoint: ω̇ averaged over the MPC's prediction step, see thrustwalk/learn/dataset.py); the
same model against the per-control-period ω̇ is reported as ``per_control_tick``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from services.crd.model import CrdModel, open_inference
from shared.args import load_from_args
from shared.config import ConfigError
from shared.crd_checkpoint import CheckpointError, load_checkpoint, resolve_checkpoint_path
from shared.crd_meta import CheckpointMeta, SplitRecord
from shared.robot import load_robot
from thrustwalk.learn.dataset import Samples
from thrustwalk.learn.episodes import Episode, discover, load_episodes
from thrustwalk.learn.plot import plot_offline
from thrustwalk.learn.residual_error import evaluate, predict_samples
from thrustwalk.provenance import cwd_relative

PLOT_START_S = 1.0  # after the start transient
PLOT_WINDOW_S = 3.0
_PRINTED = (
    "model_id",
    "episodes",
    "n_samples",
    "rmse_nominal_rad_s2",
    "rmse_crd_rad_s2",
    "reduction_pct",
    "contact_accuracy",
    "checks",
    "plot",
)


def has_episodes(data: Path) -> bool:
    """Whether ``data`` holds at least one recording."""
    return data.is_dir() and bool(discover(data))


def held_out(episodes: list[Episode], meta: CheckpointMeta) -> list[Episode]:
    """The episodes whose content hash is in neither the train nor the validation split (a
    checkpoint that records no split: every episode)."""
    split = meta.data.split if meta.data else SplitRecord(train=(), val=(), test=())
    trained = {e.sha256 for role in (split.train, split.val) for e in role}
    return [e for e in episodes if e.sha256 not in trained]


def _plot(
    inf: CrdModel,
    ep: Episode,
    metrics: dict[str, Any],
    model_id: str,
    *,
    out: Path,
    win_s: float,
) -> Path:
    s = ep.samples
    t0 = s.t_s[0] + PLOT_START_S
    sub = s.take(np.flatnonzero((s.t_s >= t0) & (s.t_s < t0 + PLOT_WINDOW_S)))
    pred = predict_samples(inf, sub)
    return plot_offline(
        out / "e1_offline.png",
        sub.t_s,
        sub.ang_acc_true,
        sub.ang_acc_nominal,
        sub.ang_acc_nominal + pred.residual,
        title=(
            f"E1 offline, held-out {ep.name} ({ep.gait}), model {model_id}: "
            f"ω̇ averaged over the MPC step ({1000 * win_s:.0f} ms) from each control tick"
        ),
        rmse=(metrics["rmse_nominal_rad_s2"], metrics["rmse_crd_rad_s2"]),
    )


def run_offline(args: argparse.Namespace, data: Path) -> int:
    """Evaluate the model on the held-out episodes of ``data``; print; 0 unless it could not."""
    try:
        cfg = load_from_args(args)
        path = args.model or resolve_checkpoint_path(cfg.crd.checkpoint, Path(cfg.configs_dir))
        ckpt = load_checkpoint(path)
        model, params = load_robot(cfg)
        window = ckpt.meta.target_window_ticks or 1  # untrained: the per-tick ω̇
        dt = cfg.rates.control_dt_s
        episodes = load_episodes(data, model, params, cfg.crd.data, dt, window_ticks=window)
        per_tick = {e.name: e for e in load_episodes(data, model, params, cfg.crd.data, dt)}
    except (ConfigError, CheckpointError, FileNotFoundError) as err:
        print(f"eval offline: {err}", file=sys.stderr)
        return 1
    held = held_out(episodes, ckpt.meta)
    if not held:
        print(f"eval offline: every episode of {data} was trained on", file=sys.stderr)
        return 1
    inf = open_inference(ckpt)
    out: dict[str, Any] = {
        "model_id": ckpt.model_id,
        "checkpoint": str(cwd_relative(Path(path))),
        "data": str(data),
        "episodes": [e.name for e in held],
        "excluded_trained_episodes": len(episodes) - len(held),
        "target_window_ticks": window,
        "target_window_s": window * dt,
        **evaluate(inf, Samples.concat([e.samples for e in held]), cfg.rates.control_per_mpc),
    }
    if window > 1:  # the same model against the per-control-period ground truth, for reference
        out["per_control_tick"] = evaluate(
            inf, Samples.concat([per_tick[e.name].samples for e in held])
        )
    out["per_gait"] = {
        gait: evaluate(inf, Samples.concat([e.samples for e in held if e.gait == gait]))
        for gait in sorted({e.gait for e in held})
    }
    out["checks"] = {
        "crd_below_nominal_all_axes": out["crd_better_all_axes"],
        "roll_reduced_50pct": out["reduction_pct"][0] >= 50.0,
    }
    out["plot"] = str(_plot(inf, held[0], out, ckpt.model_id, out=args.out, win_s=window * dt))
    (args.out / "e1_offline.json").write_text(json.dumps(out, indent=1))
    if args.json:
        print(json.dumps(out))
    else:
        for key in _PRINTED:
            print(f"{key:<22} {out.get(key)}")
    return 0 if all(out["checks"].values()) or not args.check else 1
