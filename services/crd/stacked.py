"""One state, every member, prediction and thrust Jacobian: ONE batched pass through the nets.

The crd service's per-state path. At load time the members' folded layers (see
:class:`services.crd.infer.CrdInference`: normalisation in the first layer, biases as an extra
weight row fed by a constant-1 column, a pass-through column per hidden layer) are stacked
along a leading axis, one entry per (member, subnet) group, so a layer is one ``matmul`` for
all members. Next to each primal activation (one row per leg of the subnet) runs its
forward-mode tangent ∂/∂f_i (the leg's own thrust slot; a leg's thrust reaches only its own
row), through the same stacked weights, masked by the primal's ReLU: its constant-1 column is
0, so the bias row adds nothing to it. The first layer's tangent is a constant (the thrust row
of the folded first weight, times the leg's mirroring sign), made at load time; no buffer is
allocated per call in the network.

Every floating-point operation is the one of the per-member path it replaces, in the same order
(the per-member scalar epilogue loops over members and legs, the members' means are the sums
``np.mean`` makes): the predictions are bit-identical to it, and in float32 so is
the Jacobian on the machines checked (tests/unit/services/crd/test_stacked.py).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from shared.layout import N_LEGS

FloatArray = npt.NDArray[np.float64]
AnyFloat = npt.NDArray[np.floating[Any]]

_MIN_CONTACT = 1e-9  # below it a leg's mean force is reported as the members' plain mean
_ZERO = np.float32(0.0)  # the ReLU's floor as an array scalar: no Python-float conversion per call


@dataclass(frozen=True, slots=True)
class LegPrediction:
    """One prediction, as the message wants it (BODY frame, leg order FL, FR, RL, RR)."""

    force_body_n: tuple[float, ...]  # 12: F_i before multiplying by C_i, leg-major
    contact_prob: tuple[float, ...]  # 4: C_i
    residual_rad_s2: tuple[float, float, float]  # I⁻¹ Σ C_i d_i × F_i


@dataclass(frozen=True, slots=True)
class Evaluation:
    """A prediction, its thrust Jacobian (3, 4) [rad/s² per N] if asked, and ``feature_z``."""

    prediction: LegPrediction
    jacobian: FloatArray | None
    feature_z: float


@dataclass(frozen=True, slots=True)
class FoldedNet:
    """One network as the numpy paths run it (made by :class:`services.crd.infer.CrdInference`).

    Attributes:
        layers: per layer (S, n_in + 1, n_out [+ 1]): the folded weights over their bias row,
            a hidden layer with its constant-1 pass-through column; the last is the heads'
            (force 3, contact logit 1).
        thrust_row: (S, L, n_0 + 1): the first layer's tangent ∂/∂f_i per leg (0 in the
            pass-through column).
        sign: (S, L, N_FEATURES) input mirroring per leg.
        force_mult: (4, 3) output mirroring times the force scale, per leg.
        z_sign, z_mean, z_inv_std: (4, N_FEATURES) what ``feature_z`` compares with, per leg.
    """

    layers: tuple[AnyFloat, ...]
    thrust_row: AnyFloat
    sign: AnyFloat
    force_mult: FloatArray
    z_sign: FloatArray
    z_mean: FloatArray
    z_inv_std: FloatArray

    def signature(self) -> tuple[Any, ...]:
        """Equal for nets that stack: same layer shapes, dtype, subnet layout and mirroring."""
        shapes = tuple(w.shape for w in self.layers)
        return shapes, self.layers[0].dtype, self.sign.tobytes(), self.force_mult.tobytes()


def _stack(arrays: Sequence[AnyFloat]) -> AnyFloat:
    """(M * S, ...) of M arrays (S, ...): member-major, then subnet."""
    return np.ascontiguousarray(np.concatenate(arrays, axis=0))


class StackedNets:
    """Members of one architecture, evaluated for one state in one batched pass.

    ``mean``: the members' mean as :class:`services.crd.model.CrdEnsemble` defines it (else
    the single member's own outputs; needs exactly one member). Not thread-safe (it reuses
    scratch buffers).
    """

    def __init__(self, members: Sequence[FoldedNet], *, mean: bool) -> None:
        if not members:
            raise ValueError("no networks to stack")
        if not mean and len(members) != 1:
            raise ValueError("without the mean, one network only")
        first = members[0]
        if any(m.signature() != first.signature() for m in members[1:]):
            raise ValueError("stacked networks need the same layers, dtype and leg layout")
        m = len(members)
        self._mean = mean
        s, ell, n_feat = first.sign.shape
        dtype = first.layers[0].dtype
        self._m, self._s, self._ell = m, s, ell
        self._w0 = np.stack([net.layers[0] for net in members])  # (M, S, F + 1, n_0 + 1)
        self._w = [_stack([net.layers[k] for net in members]) for k in range(1, len(first.layers))]
        self._thrust_row = np.stack([net.thrust_row for net in members])  # (M, S, L, n_0 + 1)
        self._sign = first.sign
        self._force_mult_list: list[list[float]] = first.force_mult.tolist()
        self._z_sign = first.z_sign
        self._z_mean = np.stack([net.z_mean for net in members])  # (M, 4, F)
        self._z_inv_std = np.stack([net.z_inv_std for net in members])
        # Layer k's output, (M * S, L, n_out [+ 1]) each for the primal and the tangent; the
        # heads' two in one (M * S, 2, L, 4) buffer, for one float64 cast.
        g = m * s
        widths = [w.shape[-1] for w in first.layers]
        self._head = np.zeros((g, 2, ell, widths[-1]), dtype=dtype)
        self._primal = [np.zeros((g, ell, n), dtype=dtype) for n in widths[:-1]]
        self._primal.append(self._head[:, 0])
        self._tangent = [np.zeros((g, ell, n), dtype=dtype) for n in widths[:-1]]
        self._tangent.append(self._head[:, 1])
        self._mask = [np.empty((g, ell, n), dtype=bool) for n in widths[:-1]]
        self._input = np.ones((s, ell, n_feat + 1), dtype=dtype)
        self._input_view = self._input[..., :-1]
        # the first layer's buffers seen as (M, S, L, n_0 + 1), for the broadcast over members
        self._primal0, self._mask0, self._tangent0 = (
            x[0].reshape(m, s, ell, -1) for x in (self._primal, self._mask, self._tangent)
        )

    # ------------------------------------------------------------------ the network

    def _run(self, features: AnyFloat, jacobian: bool) -> None:
        """Fill the head buffer (M * S, 2, L, 4): logits, and their tangents if ``jacobian``.

        The tangent rows take products of their own, of the primal's shape: one 8-row product
        would be ~20 % cheaper, but OpenBLAS computes 8 rows (single-threaded) with another
        kernel than 4 rows, rounding differently than the per-member path, and it runs the
        widest layer's 8-row product on 2 threads (M·N·K above its threshold), which on the
        shared 2 cores stalls for milliseconds. 4 rows by 129 by 513 stay on one thread.
        """
        np.multiply(
            features.reshape(self._sign.shape),
            self._sign,
            out=self._input_view,
            casting="same_kind",
        )
        np.matmul(self._input, self._w0, out=self._primal0)
        np.maximum(self._primal0, _ZERO, out=self._primal0)
        if jacobian:
            np.greater(self._primal0, _ZERO, out=self._mask0)
            np.multiply(self._thrust_row, self._mask0, out=self._tangent0)
        last = len(self._w) - 1
        primal, tangent, masks = self._primal, self._tangent, self._mask
        for k, w in enumerate(self._w):
            p = primal[k + 1]
            np.matmul(primal[k], w, out=p)
            if jacobian:
                np.matmul(tangent[k], w, out=tangent[k + 1])
            if k < last:
                np.maximum(p, _ZERO, out=p)
                if jacobian:
                    np.greater(p, _ZERO, out=masks[k + 1])
                    np.multiply(tangent[k + 1], masks[k + 1], out=tangent[k + 1])

    # ------------------------------------------------------------------ the physics layer

    def evaluate(
        self, features: AnyFloat, lever_m: AnyFloat, inertia_inv: AnyFloat, *, jacobian: bool
    ) -> Evaluation:
        """Prediction, Jacobian (if ``jacobian``) and ``feature_z`` of the raw (4, N_FEATURES)
        ``features`` with the lever arms d_i (4, 3) and I⁻¹ (3, 3), BODY frame.

        The epilogue runs on Python floats (16 member-legs: 74 µs against 88 µs for the same
        operations as ~50 small numpy calls, warm, on the 2-core box), per member with the
        operations of the per-member path: F = out * mult,
        C = 1 / (1 + exp(-logit)) (``math.exp``), τ = Σ_i C_i (d_i × F_i) leg by leg, ω̇_res
        row by row; the Jacobian's C with ``np.exp``, d_i × ∂(C_i F_i)/∂f_i as
        :func:`numpy.cross` computes it, then ``I⁻¹ @ τ'ᵀ`` per member with ``matmul``; the
        members' means as ``np.mean`` over them sums (from 0.0, member by member).
        """
        features = np.asarray(features)
        self._run(features, jacobian)
        m, s = self._m, self._s
        head = self._head.tolist()  # (M * S, 2, L, 4): [group][primal | tangent][leg][output]
        if s > 1:  # per member, its legs in order (a subnet's legs are contiguous)
            head = [
                [[row for grp in head[k * s : (k + 1) * s] for row in grp[j]] for j in (0, 1)]
                for k in range(m)
            ]
        mult = self._force_mult_list
        d = np.asarray(lever_m, dtype=np.float64).tolist()
        inv = np.asarray(inertia_inv, dtype=np.float64)
        (a, b, c0), (d1, e, f), (g, h, i) = inv.tolist()
        if jacobian:  # the Jacobian's C as the per-member path had it, with np.exp
            logits = self._head[:, 0, :, 3].astype(np.float64)
            sigmoid = (1.0 / (1.0 + np.exp(-logits))).reshape(m, N_LEGS).tolist()
        forces: list[list[float]] = []
        contacts: list[list[float]] = []
        residuals: list[tuple[float, float, float]] = []
        torques: list[list[tuple[float, float, float]]] = []
        for k in range(m):
            primal, tangent = head[k]
            fk: list[float] = []
            ck: list[float] = []
            tk: list[tuple[float, float, float]] = []
            tx = ty = tz = 0.0
            for leg in range(N_LEGS):
                ox, oy, oz, logit = primal[leg]
                mx, my, mz = mult[leg]
                dx, dy, dz = d[leg]
                fx, fy, fz = ox * mx, oy * my, oz * mz
                c = 1.0 / (1.0 + math.exp(-logit))
                fk += (fx, fy, fz)
                ck.append(c)
                tx += c * (dy * fz - dz * fy)
                ty += c * (dz * fx - dx * fz)
                tz += c * (dx * fy - dy * fx)
                if jacobian:  # d_i × ∂(C_i F_i)/∂f_i, as np.cross computes it
                    qx, qy, qz, ql = tangent[leg]
                    cn = sigmoid[k][leg]
                    dc = cn * (1.0 - cn) * ql
                    ex = dc * fx + cn * (qx * mx)
                    ey = dc * fy + cn * (qy * my)
                    ez = dc * fz + cn * (qz * mz)
                    tk.append((dy * ez - dz * ey, dz * ex - dx * ez, dx * ey - dy * ex))
            forces.append(fk)
            contacts.append(ck)
            torques.append(tk)
            residuals.append(
                (a * tx + b * ty + c0 * tz, d1 * tx + e * ty + f * tz, g * tx + h * ty + i * tz)
            )
        jac: FloatArray | None = None
        if jacobian:  # per member I⁻¹ @ τ'ᵀ with τ' (4, 3) row-major, as the member path had it
            jacs = np.matmul(inv, np.array(torques).transpose(0, 2, 1))  # (M, 3, 4)
            jac = np.asarray(np.add.reduce(jacs, axis=0) / m) if self._mean else jacs[0]
        z = (features * self._z_sign - self._z_mean) * self._z_inv_std
        feature_z = float(np.abs(z).max())
        if not self._mean:
            pred = LegPrediction(tuple(forces[0]), tuple(contacts[0]), residuals[0])
            return Evaluation(pred, jac, feature_z)
        # The members' means as np.mean over them sums: from 0.0, member by member, then / M.
        c_mean = []
        for leg in range(N_LEGS):
            total = 0.0
            for ck in contacts:
                total += ck[leg]
            c_mean.append(total / m)
        force = []
        for slot in range(3 * N_LEGS):
            cm = c_mean[slot // 3]
            total = 0.0
            if cm > _MIN_CONTACT:  # mean(C F) / max(mean C, 1e-9)
                for fk, ck in zip(forces, contacts, strict=True):
                    total += fk[slot] * ck[slot // 3]
                force.append(total / m / cm)
            else:  # the plain mean
                for fk in forces:
                    total += fk[slot]
                force.append(total / m)
        r = [0.0, 0.0, 0.0]
        for rk in residuals:
            r[0] += rk[0]
            r[1] += rk[1]
            r[2] += rk[2]
        pred = LegPrediction(tuple(force), tuple(c_mean), (r[0] / m, r[1] / m, r[2] / m))
        return Evaluation(pred, jac, feature_z)


def mean_contact_force(forces: AnyFloat, contacts: AnyFloat) -> tuple[FloatArray, FloatArray]:
    """Per leg: F = mean(C F) / mean(C) and mean(C), of the members' (M, …, 4, 3) and (M, …, 4)
    (below a mean contact of 1e-9, the members' plain mean force).

    A mean is ``np.add.reduce(x, axis=0) / M``: what ``np.mean(x, axis=0)`` computes, without
    its Python overhead.
    """
    m = len(forces)
    c = np.add.reduce(contacts, axis=0) / m
    cf = np.add.reduce(forces * contacts[..., None], axis=0) / m
    if c.min() > _MIN_CONTACT:  # every leg: cf / max(c, 1e-9) is cf / c
        return np.asarray(cf / c[..., None], dtype=np.float64), np.asarray(c, dtype=np.float64)
    plain = np.add.reduce(forces, axis=0) / m
    safe = np.maximum(c, _MIN_CONTACT)[..., None]
    force = np.where(c[..., None] > _MIN_CONTACT, cf / safe, plain)
    return np.asarray(force, dtype=np.float64), np.asarray(c, dtype=np.float64)
