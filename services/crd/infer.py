"""The fast path: the CRD network in plain numpy, equal to the torch model (tests check it).

At load time the input normalisation is folded into the first layer and the output mirroring
and force scale into a per-leg (4, 3) multiplier, so a prediction is: one sign multiply (the
right legs' mirroring), then per layer one batched matmul over the S subnets (the legs of one
subnet are rows of the same product) and one ReLU. float32 by default (sgemm is ~2x faster than
dgemm at these sizes, and the weights are float32 anyway); float64 for verification. One state
runs through :class:`services.crd.stacked.StackedNets` (with its thrust Jacobian in the same
pass), a batch of states through :meth:`CrdInference.forward_batch`.

No torch import: the crd service starts in well under a second.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from services.crd.stacked import Evaluation, FoldedNet, LegPrediction, StackedNets
from shared.crd_checkpoint import Checkpoint
from shared.crd_layout import sharing_layout
from shared.features import FEATURE_SLOTS
from shared.layout import N_LEGS

FloatArray = npt.NDArray[np.float64]
AnyFloat = npt.NDArray[np.floating[Any]]
THRUST_SLOT = FEATURE_SLOTS["thrust"][0].start


def residual_of(
    force: FloatArray, contact: FloatArray, lever_m: FloatArray, inertia_inv: FloatArray
) -> FloatArray:
    """(N, 3) ω̇_res = I⁻¹ Σ_i d_i × (C_i F_i), batched: the physics layer of every model."""
    torque = np.cross(lever_m, force * contact[..., None]).sum(axis=1)
    return np.asarray(np.einsum("nij,nj->ni", inertia_inv, torque), dtype=np.float64)


def _augmented(w: AnyFloat, b: AnyFloat, *, hidden: bool) -> AnyFloat:
    """(S, n_in + 1, n_out [+ 1]): ``w`` over its bias row ``b``; a hidden layer gets a
    pass-through column that maps the constant-1 input to a constant-1 output."""
    wb = np.concatenate([w, b], axis=1)
    if not hidden:
        return wb
    one = np.zeros((*wb.shape[:2], 1), dtype=wb.dtype)
    one[:, -1, 0] = 1.0
    return np.concatenate([wb, one], axis=2)


class CrdInference:
    """Numpy forward pass of a checkpoint. Not thread-safe (it reuses scratch buffers).

    Layout of the folded model: every layer's bias is an extra weight row fed by a constant-1
    column at the end of each activation buffer, and every hidden layer has an extra output
    column that copies that 1 through (weight 1 from the bias row, 0 elsewhere; ReLU(1) = 1).
    So a hidden layer's output buffer already is the next layer's input: a layer is one
    ``matmul`` plus one in-place ``maximum`` on a contiguous buffer. The input normalisation is
    folded into the first layer, the right legs' mirroring is one multiply.
    """

    def __init__(self, ckpt: Checkpoint, dtype: npt.DTypeLike = np.float32) -> None:
        layout = sharing_layout(ckpt.sharing)
        self.model_id = ckpt.model_id
        s, ell = layout.n_subnets, layout.legs_per_subnet
        a = ckpt.arrays
        mean = a["feat_mean"].astype(np.float64)  # (S, N_FEATURES)
        std = a["feat_std"].astype(np.float64)
        n_layers = len(ckpt.hidden)
        weights = [a[f"trunk.{k}.weight"].astype(np.float64) for k in range(n_layers)]
        biases = [a[f"trunk.{k}.bias"].astype(np.float64) for k in range(n_layers)]
        # (x - mean) / std @ W + b = x @ (W / std^T) + (b - (mean / std) @ W)
        biases[0] = biases[0] - np.matmul((mean / std)[:, None, :], weights[0])
        weights[0] = weights[0] / std[:, :, None]
        weights.append(np.concatenate([a["force_head.weight"], a["contact_head.weight"]], -1))
        biases.append(np.concatenate([a["force_head.bias"], a["contact_head.bias"]], -1))
        # (W, b) per layer, (S, n_in, n_out) and (S, 1, n_out): the batched offline path
        self._layers = [
            (w.astype(dtype), b.astype(dtype)) for w, b in zip(weights, biases, strict=True)
        ]
        self._sign = layout.input_signs().reshape(s, ell, -1).astype(dtype)
        self._force_mult = layout.force_signs() * float(a["force_scale"])
        # d(input)/d(f_i) is one-hot at the thrust slot (times the mirroring sign), so the first
        # layer's tangent is that row of W_0 (biases have no tangent; 0 in the 1-column)
        w0 = self._layers[0][0]
        thrust_row = self._sign[..., THRUST_SLOT, None] * w0[:, None, THRUST_SLOT, :]
        # per leg (subnet-major, as the sign layout): where the training split's features sat
        self.folded = FoldedNet(
            layers=tuple(
                _augmented(w, b, hidden=k < n_layers) for k, (w, b) in enumerate(self._layers)
            ),
            thrust_row=np.concatenate([thrust_row, np.zeros_like(thrust_row[..., :1])], -1),
            sign=self._sign,
            force_mult=self._force_mult,
            z_sign=self._sign.reshape(N_LEGS, -1).astype(np.float64),
            z_mean=np.repeat(mean, ell, axis=0),
            z_inv_std=1.0 / np.repeat(std, ell, axis=0),
        )
        self._stacked = StackedNets([self.folded], mean=False)

    def feature_z_scores(self, features: AnyFloat) -> FloatArray:
        """(4, N_FEATURES) z-scores of ``features`` against the training split.

        Each (mirrored) feature against the mean and standard deviation the network normalises
        with: how far outside its training data this input is.
        """
        f = self.folded
        z = (np.asarray(features) * f.z_sign - f.z_mean) * f.z_inv_std
        return np.asarray(z, dtype=np.float64)

    def feature_z(self, features: AnyFloat) -> float:
        """The largest |z-score| of ``features`` (4, N_FEATURES): what the MPC's trust region
        (``mpc.crd.trust_z``) reads."""
        return float(np.abs(self.feature_z_scores(features)).max())

    def forward_batch(self, features: FloatArray) -> tuple[FloatArray, FloatArray]:
        """(N, 4, N_FEATURES) raw features -> F (N, 4, 3) [N, BODY] and C (N, 4); for offline evaluation."""
        n = features.shape[0]
        s, ell = self._sign.shape[0], self._sign.shape[1]
        x = (np.asarray(features).reshape(n, s, ell, -1) * self._sign).astype(self._sign.dtype)
        h = x.transpose(1, 0, 2, 3).reshape(s, n * ell, -1)
        last = len(self._layers) - 1
        for k, (w, b) in enumerate(self._layers):
            h = np.matmul(h, w) + b
            if k < last:
                np.maximum(h, 0.0, out=h)
        out = h.reshape(s, n, ell, 4).transpose(1, 0, 2, 3).reshape(n, N_LEGS, 4)
        out64 = out.astype(np.float64)
        return out64[..., :3] * self._force_mult, 1.0 / (1.0 + np.exp(-out64[..., 3]))

    def residual_batch(
        self, features: FloatArray, lever_m: FloatArray, inertia_inv: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Batched :meth:`predict`: F (N, 4, 3), C (N, 4), ω̇_res (N, 3)."""
        force, contact = self.forward_batch(features)
        return force, contact, residual_of(force, contact, lever_m, inertia_inv)

    def evaluate(
        self, features: AnyFloat, lever_m: AnyFloat, inertia_inv: AnyFloat, *, jacobian: bool = True
    ) -> Evaluation:
        """:meth:`predict`, :meth:`thrust_jacobian` (if ``jacobian``) and :meth:`feature_z` of
        one state from ONE pass through the network (the crd service's call)."""
        return self._stacked.evaluate(features, lever_m, inertia_inv, jacobian=jacobian)

    def thrust_jacobian(
        self,
        features: AnyFloat,
        lever_m: AnyFloat,
        inertia_inv: AnyFloat,
        *,
        forward_done: bool = False,
    ) -> FloatArray:
        """(3, 4) ∂ω̇_res/∂f_i [rad/s² per N]: how the residual moves with leg i's thrust slot.

        Forward-mode differentiation through each leg's MLP (its thrust feature only reaches
        its own F_i and C_i): ∂(C_i F_i)/∂f_i = C_i' F_i + C_i F_i', then I⁻¹ (d_i × ·). The
        residual's thrust dependence is large (friction at the stance feet opposes the
        props): a controller that treats ω̇_res as independent of its thrust needs this to
        linearise ω̇ ≈ (B + J) f + (ω̇_res - J f_applied) instead (models/README.md).
        The tangent rides along the forward pass (:meth:`evaluate`), so ``forward_done`` (the
        last call was :meth:`predict` on the same ``features``) changes nothing.
        """
        del forward_done
        jac = self.evaluate(features, lever_m, inertia_inv, jacobian=True).jacobian
        assert jac is not None
        return jac

    def predict(
        self, features: AnyFloat, lever_m: AnyFloat, inertia_inv: AnyFloat
    ) -> LegPrediction:
        """Per-leg F and C, and ω̇_res = I⁻¹ Σ C_i d_i × F_i [rad/s², BODY frame].

        ``lever_m`` (4, 3) are the CoM-to-contact arms d_i and ``inertia_inv`` (3, 3) the inverse
        whole-body inertia about the CoM, both BODY frame.
        """
        return self.evaluate(features, lever_m, inertia_inv, jacobian=False).prediction
