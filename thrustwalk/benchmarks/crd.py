"""What the CRD costs per MPC tick, in-process (no bus).

* ``crd_infer_us``: the numpy network for the four legs + the physics layer
  (I⁻¹ Σ C_i d_i × F_i), given features, lever arms and I⁻¹, without the thrust Jacobian.
* ``crd_evaluate_us``: the same with the thrust Jacobian and ``feature_z`` (one pass): what the
  crd core runs per state, and what CrdPrediction.infer_us is.
* ``crd_predict_us``: one whole prediction from a RobotState: Pinocchio kinematics, the 24-d
  features, lever arms, I⁻¹, the network with the Jacobian, and building the CrdPrediction.

The model is ``crd.checkpoint`` when it loads, else an untrained network of the configured
architecture (same cost); ``crd_model`` says which. For an ensemble checkpoint,
``crd_member_infer_us`` is one member alone in the same run, the baseline of its ratio.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import numpy as np

from services.crd.core import CrdPredictor
from services.crd.infer import CrdInference
from services.crd.model import open_inference
from shared.config import load_stack
from shared.crd_checkpoint import (
    CheckpointError,
    load_checkpoint,
    random_checkpoint,
    resolve_checkpoint_path,
)
from shared.features import contact_lever_arms, leg_features
from shared.robot import load_robot
from shared.stats import percentiles_us
from thrustwalk.benchmarks.sample import sample_state

_WARMUP = 200


def _times(fn: Any, n: int) -> list[float]:
    for _ in range(_WARMUP):
        fn()
    out = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def bench_crd(args: argparse.Namespace) -> dict[str, Any]:
    """``crd_infer_us``, ``crd_evaluate_us`` and ``crd_predict_us`` (p50/p99) over ``args.n``
    samples."""
    cfg = load_stack([])
    try:
        ckpt = load_checkpoint(resolve_checkpoint_path(cfg.crd.checkpoint, Path(cfg.configs_dir)))
    except CheckpointError:
        ckpt = random_checkpoint(cfg.crd.net.hidden, cfg.crd.net.sharing)
    model, params = load_robot(cfg)
    inf = open_inference(ckpt)
    predictor = CrdPredictor(model, params, inf)
    state = sample_state(5)
    kin = model.kinematics(np.asarray(state.joint_pos_rad))
    features = leg_features(state, kin)
    lever = contact_lever_arms(state, kin, params.contact.foot_radius_m)
    inertia_inv = np.linalg.inv(kin.inertia_kg_m2)
    n = max(int(args.n), 100)
    out: dict[str, Any] = {
        "crd_model": ckpt.model_id,
        "crd_infer_us": percentiles_us(
            _times(lambda: inf.predict(features, lever, inertia_inv), n)
        ),
        "crd_evaluate_us": percentiles_us(
            _times(lambda: inf.evaluate(features, lever, inertia_inv), n)
        ),
        "crd_predict_us": percentiles_us(_times(lambda: predictor.predict(state), n)),
    }
    if ckpt.members:
        one = CrdInference(ckpt.members[0])
        member = percentiles_us(_times(lambda: one.predict(features, lever, inertia_inv), n))
        out["crd_ensemble_members"] = len(ckpt.members)
        out["crd_member_infer_us"] = member
        out["crd_ensemble_infer_ratio_p50"] = out["crd_infer_us"]["p50"] / member["p50"]
    return out


def bench_crd_predict(args: argparse.Namespace) -> dict[str, Any]:
    """``crd_predict_us`` of ``bench_crd``: the model the service loads (the shipped ensemble),
    with the thrust Jacobian the MPC linearises with, from a RobotState to a CrdPrediction."""
    out = bench_crd(args)
    return {
        "crd_predict_us": {**out["crd_predict_us"], "n": max(int(args.n), 100)},
        "crd_model": out["crd_model"],
        "crd_ensemble_members": out.get("crd_ensemble_members", 1),
    }
