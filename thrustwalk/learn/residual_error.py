"""Offline evaluation (E1): how well nominal and nominal + CRD predict ω̇ on held-out samples.

Numpy only (it runs the same :class:`services.crd.infer.CrdInference` the service runs).
Errors are against the simulator's ground truth ω̇_true (the mean over each control period,
BODY frame, rad/s²): nominal = ω̇_true - ω̇_nominal, CRD = ω̇_true - (ω̇_nominal + ω̇_res).
When ground-truth contact forces are present, ``oracle`` is the same physics layer fed with
the TRUE forces and contacts, I⁻¹ Σ d_i × F_i: how much of the residual contact forces explain.
With contact labels, ``thrust_sensitivity_rad_s2_per_n`` is how much each leg's share of ω̇_res
moves per newton of its own thrust (the derivative the MPC linearises with), split by the
label: a leg out of contact has no ground reaction, so there physics says zero.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from services.crd.model import CrdModel
from shared.features import FEATURE_SLOTS
from thrustwalk.learn.dataset import Samples

FloatArray = npt.NDArray[np.float64]
AXES = ("roll", "pitch", "yaw")
_THRUST = FEATURE_SLOTS["thrust"][0]


@dataclass
class Predictions:
    """Per-sample predictions for a Samples set."""

    force_body_n: FloatArray  # (N, 4, 3)
    contact_prob: FloatArray  # (N, 4)
    residual: FloatArray  # (N, 3)


def predict_samples(inf: CrdModel, s: Samples, chunk: int = 4096) -> Predictions:
    """Run the numpy network over every sample (in chunks)."""
    parts = [
        inf.residual_batch(
            s.features[i : i + chunk], s.lever_m[i : i + chunk], s.inertia_inv[i : i + chunk]
        )
        for i in range(0, len(s), chunk)
    ]
    return Predictions(*(np.concatenate([p[k] for p in parts]) for k in range(3)))


def oracle_residual(s: Samples) -> FloatArray | None:
    """I⁻¹ Σ d_i × F_i with the ground-truth contact forces (None without them)."""
    if s.force_body_n is None:
        return None
    torque = np.cross(s.lever_m, s.force_body_n).sum(axis=1)
    return np.asarray(np.einsum("nij,nj->ni", s.inertia_inv, torque))


def rmse(err: FloatArray) -> list[float]:
    """Per-axis RMSE of (N, 3) errors."""
    return [float(v) for v in np.sqrt(np.mean(err * err, axis=0))]


def metrics(s: Samples, pred: Predictions) -> dict[str, Any]:
    """RMSE per axis (nominal, CRD, oracle), the reduction, and contact accuracy."""
    nominal = rmse(s.ang_acc_true - s.ang_acc_nominal)
    crd = rmse(s.ang_acc_true - s.ang_acc_nominal - pred.residual)
    out: dict[str, Any] = {
        "n_samples": len(s),
        "axes": list(AXES),
        "rmse_nominal_rad_s2": nominal,
        "rmse_crd_rad_s2": crd,
        "reduction_pct": [
            100.0 * (1.0 - c / n) if n > 0 else 0.0 for n, c in zip(nominal, crd, strict=True)
        ],
        "crd_better_all_axes": all(c < n for n, c in zip(nominal, crd, strict=True)),
    }
    oracle = oracle_residual(s)
    if oracle is not None:
        out["rmse_oracle_forces_rad_s2"] = rmse(s.ang_acc_true - s.ang_acc_nominal - oracle)
    if s.contact is not None:
        hit = (pred.contact_prob > 0.5) == (s.contact > 0.5)
        out["contact_accuracy"] = float(np.mean(hit))
        out["contact_accuracy_per_leg"] = [float(v) for v in np.mean(hit, axis=0)]
        if s.force_body_n is not None:
            err = pred.force_body_n * pred.contact_prob[..., None] - s.force_body_n
            out["force_rmse_n"] = rmse(err.reshape(-1, 3))
    return out


def _leg_shares(inf: CrdModel, features: FloatArray, s: Samples) -> FloatArray:
    """(N, 4, 3) each leg's share of ω̇_res, I⁻¹ (d_i × C_i F_i), for ``features`` (N, 4, F)."""
    force, contact = inf.forward_batch(features)
    torque = np.cross(s.lever_m, force * contact[..., None])
    return np.asarray(np.einsum("nij,nlj->nli", s.inertia_inv, torque))


def thrust_sensitivity(
    inf: CrdModel, s: Samples, delta_n: float = 4.0, chunk: int = 4096
) -> dict[str, list[float]] | None:
    """Per-axis RMS over (sample, leg) of Δ(leg share) / δ for the leg's thrust raised by δ
    [rad/s² per N], for legs labelled in and out of contact; None without labels."""
    if s.contact is None:
        return None
    parts = []
    for i in range(0, len(s), chunk):
        sub = s.take(slice(i, i + chunk))
        raised = sub.features.copy()
        raised[..., _THRUST] += delta_n
        parts.append(_leg_shares(inf, raised, sub) - _leg_shares(inf, sub.features, sub))
    slope = np.concatenate(parts) / delta_n
    down = s.contact > 0.5
    return {
        "in_contact": rmse(slope[down]),
        "out_of_contact": rmse(slope[~down]),
    }


def evaluate(inf: CrdModel, s: Samples, mpc_every: int | None = None) -> dict[str, Any]:
    """:func:`metrics` on all samples, and on MPC ticks only (``tick % mpc_every == 0``)."""
    pred = predict_samples(inf, s)
    out = metrics(s, pred)
    sensitivity = thrust_sensitivity(inf, s)
    if sensitivity is not None:
        out["thrust_sensitivity_rad_s2_per_n"] = sensitivity
    if mpc_every and mpc_every > 1:
        idx = np.flatnonzero(s.tick % mpc_every == 0)
        sub = Predictions(pred.force_body_n[idx], pred.contact_prob[idx], pred.residual[idx])
        out["mpc_ticks"] = metrics(s.take(idx), sub)
    return out
