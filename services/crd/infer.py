"""The fast path: the CRD network in plain numpy, equal to the torch model (tests check it).

At load time the input normalisation is folded into the first layer and the output mirroring
and force scale into a per-leg (4, 3) multiplier, so a prediction is: one sign multiply (the
right legs' mirroring), then per layer one batched matmul over the S subnets (the legs of one
subnet are rows of the same product) and one ReLU. float32 by default (sgemm is ~2x faster than
dgemm at these sizes, and the weights are float32 anyway); float64 for verification.

No torch import: the crd service starts in well under a second.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from shared.crd_checkpoint import Checkpoint
from shared.crd_layout import sharing_layout
from shared.features import FEATURE_SLOTS
from shared.layout import N_LEGS

FloatArray = npt.NDArray[np.float64]
AnyFloat = npt.NDArray[np.floating[Any]]
THRUST_SLOT = FEATURE_SLOTS["thrust"][0].start


@dataclass(frozen=True, slots=True)
class LegPrediction:
    """One prediction, as the message wants it (BODY frame, leg order FL, FR, RL, RR)."""

    force_body_n: tuple[float, ...]  # 12: F_i before multiplying by C_i, leg-major
    contact_prob: tuple[float, ...]  # 4: C_i
    residual_rad_s2: tuple[float, float, float]  # I⁻¹ Σ C_i d_i × F_i


def residual_of(
    force: FloatArray, contact: FloatArray, lever_m: FloatArray, inertia_inv: FloatArray
) -> FloatArray:
    """(N, 3) ω̇_res = I⁻¹ Σ_i d_i × (C_i F_i), batched: the physics layer of every model."""
    torque = np.cross(lever_m, force * contact[..., None]).sum(axis=1)
    return np.asarray(np.einsum("nij,nj->ni", inertia_inv, torque), dtype=np.float64)


_ZERO = np.float32(0.0)  # the ReLU's floor as an array scalar: no Python-float conversion per call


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
    ``matmul`` plus one in-place ``maximum`` on a contiguous buffer (a ReLU written into a
    strided view costs ~0.7 µs more per layer). The input normalisation is folded into the
    first layer, the right legs' mirroring is one multiply.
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
        self._w = [_augmented(w, b, hidden=k < n_layers) for k, (w, b) in enumerate(self._layers)]
        self._input = np.ones((s, ell, weights[0].shape[1] + 1), dtype=dtype)
        self._input_view = self._input[..., :-1]
        self._pre = [np.empty((s, ell, w.shape[-1]), dtype=dtype) for w in self._w]
        # layer k's input: the ones-padded features, then each hidden layer's output in place
        self._act = [self._input, *self._pre[:-1]]
        self._sign = layout.input_signs().reshape(s, ell, -1).astype(dtype)
        # per leg (subnet-major, as the sign layout): where the training split's features sat
        self._z_sign = self._sign.reshape(N_LEGS, -1).astype(np.float64)
        self._z_mean = np.repeat(mean, ell, axis=0)
        self._z_inv_std = 1.0 / np.repeat(std, ell, axis=0)
        self._force_mult = layout.force_signs() * float(a["force_scale"])
        self._force_mult_list: list[list[float]] = self._force_mult.tolist()
        self._flat: tuple[AnyFloat, AnyFloat, list[tuple[AnyFloat, AnyFloat, AnyFloat]]] | None = (
            None
        )
        if s == 1:  # 2-D views of the same buffers, as (input, weight, output) per layer
            self._flat = (
                self._sign[0],
                self._input_view[0],
                [(a[0], w[0], p[0]) for a, w, p in zip(self._act, self._w, self._pre, strict=True)],
            )

    def _logits(self, features: AnyFloat) -> AnyFloat:
        """(4, 4) raw head outputs: force (3, before scaling and mirroring) + contact logit."""
        if self._flat is not None:  # one subnet: 2-D np.dot dispatches ~2 µs faster
            sign, into, layers = self._flat
            np.multiply(features, sign, out=into, casting="same_kind")
            dot, relu = np.dot, np.maximum
            for a, w, out in layers[:-1]:
                dot(a, w, out=out)
                relu(out, _ZERO, out=out)
            a, w, out = layers[-1]
            dot(a, w, out=out)
            return out
        x = np.asarray(features).reshape(self._sign.shape)
        np.multiply(x, self._sign, out=self._input_view, casting="same_kind")
        last = len(self._w) - 1
        for k, w in enumerate(self._w):
            np.matmul(self._act[k], w, out=self._pre[k])
            if k < last:
                np.maximum(self._pre[k], _ZERO, out=self._pre[k])
        return self._pre[last].reshape(N_LEGS, 4)

    def feature_z_scores(self, features: AnyFloat) -> FloatArray:
        """(4, N_FEATURES) z-scores of ``features`` against the training split.

        Each (mirrored) feature against the mean and standard deviation the network normalises
        with: how far outside its training data this input is.
        """
        z = (np.asarray(features) * self._z_sign - self._z_mean) * self._z_inv_std
        return np.asarray(z, dtype=np.float64)

    def feature_z(self, features: AnyFloat) -> float:
        """The largest |z-score| of ``features`` (4, N_FEATURES): what the MPC's trust region
        (``mpc.crd.trust_z``) reads."""
        return float(np.abs(self.feature_z_scores(features)).max())

    def forward(self, features: FloatArray) -> tuple[FloatArray, FloatArray]:
        """(4, N_FEATURES) raw features -> force F_i (4, 3) [N, BODY] and contact probability C_i (4,)."""
        out = self._logits(features).astype(np.float64)
        return out[:, :3] * self._force_mult, 1.0 / (1.0 + np.exp(-out[:, 3]))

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
        Needs the forward pass's ReLU masks (the tangent's), in the model's dtype: it runs it,
        unless ``forward_done`` says this object's last call was :meth:`predict` on the same
        ``features`` (its scratch buffers still hold that pass; the crd service's order).
        """
        logits = self._pre[-1].reshape(N_LEGS, 4) if forward_done else self._logits(features)
        out = logits.astype(np.float64)
        # d(input)/d(f_i) is one-hot at the thrust slot (times the mirroring sign), so the first
        # layer's tangent is that row of W_0; biases have no tangent.
        w0 = self._layers[0][0]
        t = self._sign[..., THRUST_SLOT, None] * w0[:, None, THRUST_SLOT, :]
        for k in range(1, len(self._layers)):
            relu_on = self._pre[k - 1][..., : t.shape[-1]] > 0.0
            t = np.matmul(t * relu_on, self._layers[k][0])
        dout = np.asarray(t, dtype=np.float64).reshape(N_LEGS, 4)
        force, dforce = out[:, :3] * self._force_mult, dout[:, :3] * self._force_mult
        c = 1.0 / (1.0 + np.exp(-out[:, 3]))
        dc = c * (1.0 - c) * dout[:, 3]
        deff = dc[:, None] * force + c[:, None] * dforce  # (4, 3) d(C_i F_i)/d f_i
        torque = np.cross(np.asarray(lever_m, dtype=np.float64), deff)  # (4, 3) per leg
        return np.asarray(np.asarray(inertia_inv, dtype=np.float64) @ torque.T)

    def predict(
        self, features: AnyFloat, lever_m: AnyFloat, inertia_inv: AnyFloat
    ) -> LegPrediction:
        """Per-leg F and C, and ω̇_res = I⁻¹ Σ C_i d_i × F_i [rad/s², BODY frame].

        ``lever_m`` (4, 3) are the CoM-to-contact arms d_i and ``inertia_inv`` (3, 3) the inverse
        whole-body inertia about the CoM, both BODY frame. The epilogue (scaling, sigmoid,
        cross products, I⁻¹) runs on Python floats: at 4 legs that beats a dozen tiny numpy
        calls, and the message wants tuples anyway.
        """
        out = self._logits(features).tolist()
        force: list[float] = []
        contact: list[float] = []
        tx = ty = tz = 0.0
        for (ox, oy, oz, logit), (mx, my, mz), (dx, dy, dz) in zip(
            out, self._force_mult_list, lever_m.tolist(), strict=True
        ):
            fx, fy, fz = ox * mx, oy * my, oz * mz
            c = 1.0 / (1.0 + math.exp(-logit))
            force += (fx, fy, fz)
            contact.append(c)
            tx += c * (dy * fz - dz * fy)
            ty += c * (dz * fx - dx * fz)
            tz += c * (dx * fy - dy * fx)
        (a, b, c0), (d, e, f), (g, h, i) = inertia_inv.tolist()
        residual = (a * tx + b * ty + c0 * tz, d * tx + e * ty + f * tz, g * tx + h * ty + i * tz)
        return LegPrediction(tuple(force), tuple(contact), residual)
