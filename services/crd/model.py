"""An ensemble of CRD networks: the mean of its members' contact-weighted forces.

Training seeds of one recipe, one data set and one split can disagree in the closed loop (the
cat gait's roll on opposite sides of nominal's, findings.md, session 15): averaging the members
reduces the part of a model's error that is the seed's. What is averaged is what the MPC reads,
C_i F_i per leg: so the residual I⁻¹ Σ d_i × (C_i F_i) and its thrust Jacobian are exactly the
members' means (both are linear in C_i F_i). The message's per-leg fields stay consistent with
that: contact C_i is the members' mean, force F_i the mean of C_i F_i over that mean, so
Σ C_i d_i × F_i still gives the residual. ``feature_z`` is the members' largest (each member
normalises with its own training statistics).

Members must come from one data set and one split (:func:`ensemble_checkpoint` checks): the
held-out split then stays held out for the ensemble, and its MPC calibration is measured on the
training split every member was trained on.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from services.crd.infer import AnyFloat, CrdInference, FloatArray, LegPrediction, residual_of
from shared.crd_checkpoint import Checkpoint

_MIN_CONTACT = 1e-9  # below it a leg's mean force is reported as the members' plain mean


def _mean_contact_force(
    forces: Sequence[FloatArray], contacts: Sequence[FloatArray]
) -> tuple[FloatArray, FloatArray]:
    """Per leg: F = mean(C F) / mean(C) and mean(C), from the members' (…, 4, 3) and (…, 4)."""
    c = np.mean(contacts, axis=0)
    cf = np.mean([f * k[..., None] for f, k in zip(forces, contacts, strict=True)], axis=0)
    plain = np.mean(forces, axis=0)
    safe = np.maximum(c, _MIN_CONTACT)[..., None]
    force = np.where(c[..., None] > _MIN_CONTACT, cf / safe, plain)
    return np.asarray(force, dtype=np.float64), np.asarray(c, dtype=np.float64)


class CrdEnsemble:
    """The members' mean, with the interface of :class:`CrdInference`. Not thread-safe."""

    def __init__(self, members: Sequence[CrdInference], model_id: str) -> None:
        if not members:
            raise ValueError("an ensemble needs at least one member")
        self.members = tuple(members)
        self.model_id = model_id

    def predict(
        self, features: AnyFloat, lever_m: AnyFloat, inertia_inv: AnyFloat
    ) -> LegPrediction:
        """The members' mean prediction (see the module docstring for what is averaged)."""
        preds = [m.predict(features, lever_m, inertia_inv) for m in self.members]
        forces = [np.asarray(p.force_body_n).reshape(-1, 3) for p in preds]
        contacts = [np.asarray(p.contact_prob) for p in preds]
        force, contact = _mean_contact_force(forces, contacts)
        residual = np.mean([p.residual_rad_s2 for p in preds], axis=0)
        r = residual.tolist()
        return LegPrediction(
            tuple(force.ravel().tolist()), tuple(contact.tolist()), (r[0], r[1], r[2])
        )

    def thrust_jacobian(
        self,
        features: AnyFloat,
        lever_m: AnyFloat,
        inertia_inv: AnyFloat,
        *,
        forward_done: bool = False,
    ) -> FloatArray:
        """(3, 4) mean of the members' ∂ω̇_res/∂f_i (each keeps its own last forward pass)."""
        jacs = [
            m.thrust_jacobian(features, lever_m, inertia_inv, forward_done=forward_done)
            for m in self.members
        ]
        return np.asarray(np.mean(jacs, axis=0), dtype=np.float64)

    def feature_z_scores(self, features: AnyFloat) -> FloatArray:
        """Per element, the member z-score of largest magnitude (same shape as one member's)."""
        z = np.stack([m.feature_z_scores(features) for m in self.members])
        pick = np.abs(z).argmax(axis=0)[None]
        return np.asarray(np.take_along_axis(z, pick, axis=0)[0], dtype=np.float64)

    def feature_z(self, features: AnyFloat) -> float:
        """The largest |z-score| over the members: the trust region reads it."""
        return max(m.feature_z(features) for m in self.members)

    def forward_batch(self, features: FloatArray) -> tuple[FloatArray, FloatArray]:
        """(N, 4, F) -> F (N, 4, 3) and C (N, 4), averaged as :meth:`predict` does."""
        outs = [m.forward_batch(features) for m in self.members]
        return _mean_contact_force([f for f, _ in outs], [c for _, c in outs])

    def residual_batch(
        self, features: FloatArray, lever_m: FloatArray, inertia_inv: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Batched :meth:`predict`: F (N, 4, 3), C (N, 4), ω̇_res (N, 3)."""
        force, contact = self.forward_batch(features)
        return force, contact, residual_of(force, contact, lever_m, inertia_inv)


#: What the crd service, the offline evaluation and the calibration run: one network or several.
CrdModel = CrdInference | CrdEnsemble


def open_inference(ckpt: Checkpoint, dtype: npt.DTypeLike = np.float32) -> CrdModel:
    """The numpy model of ``ckpt``: one network, or the ensemble of its members."""
    if not ckpt.members:
        return CrdInference(ckpt, dtype=dtype)
    return CrdEnsemble([CrdInference(m, dtype=dtype) for m in ckpt.members], ckpt.model_id)
