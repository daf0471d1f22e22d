"""An ensemble of CRD networks: the mean of its members' contact-weighted forces.

Training seeds of one recipe, one data set and one split can disagree in the closed loop (the
cat gait's roll on opposite sides of nominal's, docs/decisions.md): averaging the members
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

from services.crd.infer import AnyFloat, CrdInference, FloatArray, residual_of
from services.crd.stacked import Evaluation, LegPrediction, StackedNets, mean_contact_force
from shared.crd_checkpoint import Checkpoint


class CrdEnsemble:
    """The members' mean, with the interface of :class:`CrdInference`. Not thread-safe.

    Members of one architecture (the usual case: seeds of one recipe) run as ONE stacked pass
    (:class:`services.crd.stacked.StackedNets`); otherwise each member runs alone and the
    same means are taken.
    """

    def __init__(self, members: Sequence[CrdInference], model_id: str) -> None:
        if not members:
            raise ValueError("an ensemble needs at least one member")
        self.members = tuple(members)
        self.model_id = model_id
        sig = members[0].folded.signature()
        same = all(m.folded.signature() == sig for m in members[1:])
        self._stacked = StackedNets([m.folded for m in members], mean=True) if same else None

    def evaluate(
        self, features: AnyFloat, lever_m: AnyFloat, inertia_inv: AnyFloat, *, jacobian: bool = True
    ) -> Evaluation:
        """:meth:`predict`, :meth:`thrust_jacobian` (if ``jacobian``) and :meth:`feature_z` of
        one state (the crd service's call)."""
        if self._stacked is not None:
            return self._stacked.evaluate(features, lever_m, inertia_inv, jacobian=jacobian)
        each = [m.evaluate(features, lever_m, inertia_inv, jacobian=jacobian) for m in self.members]
        preds = [e.prediction for e in each]
        force, contact = mean_contact_force(
            np.asarray([p.force_body_n for p in preds]).reshape(len(preds), -1, 3),
            np.asarray([p.contact_prob for p in preds]),
        )
        r = np.mean([p.residual_rad_s2 for p in preds], axis=0).tolist()
        jac = (
            np.asarray(np.mean([e.jacobian for e in each if e.jacobian is not None], axis=0))
            if jacobian
            else None
        )
        return Evaluation(
            LegPrediction(
                tuple(force.ravel().tolist()), tuple(contact.tolist()), (r[0], r[1], r[2])
            ),
            jac,
            max(e.feature_z for e in each),
        )

    def predict(
        self, features: AnyFloat, lever_m: AnyFloat, inertia_inv: AnyFloat
    ) -> LegPrediction:
        """The members' mean prediction (see the module docstring for what is averaged)."""
        return self.evaluate(features, lever_m, inertia_inv, jacobian=False).prediction

    def thrust_jacobian(
        self,
        features: AnyFloat,
        lever_m: AnyFloat,
        inertia_inv: AnyFloat,
        *,
        forward_done: bool = False,
    ) -> FloatArray:
        """(3, 4) mean of the members' ∂ω̇_res/∂f_i (``forward_done`` changes nothing, as for
        :meth:`CrdInference.thrust_jacobian`)."""
        del forward_done
        jac = self.evaluate(features, lever_m, inertia_inv, jacobian=True).jacobian
        assert jac is not None
        return jac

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
        return mean_contact_force(
            np.asarray([f for f, _ in outs]), np.asarray([c for _, c in outs])
        )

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
