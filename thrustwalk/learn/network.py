"""The CRD network (torch): per-leg MLPs predicting ground reaction force and contact.

For every leg i a subnetwork maps the 24-d features of :mod:`shared.features` through
24 -> 64 -> 128 -> 512 -> 64 (ReLU) to a shared embedding, and from it to a force head
F_i (3, BODY frame, newtons) and a contact head C_i (1, sigmoid). The residual angular
acceleration is the paper's

    ω̇_res = I⁻¹ Σ_i C_i (d_i × F_i)        [rad/s², BODY frame]

with d_i the CoM-to-contact lever arm (BODY frame, from :func:`shared.features.contact_lever_arms`)
and I the whole-body inertia about the CoM in BODY axes (the caller passes I⁻¹).

Which legs share weights is :mod:`shared.crd_layout`. Input normalisation (per subnet, over
the mirrored features) and the force scale are buffers, so a checkpoint is self-contained.
Subnet weights are stacked (S, in, out) and applied with one batched matmul per layer.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
import torch
from torch import Tensor, nn

from shared.config.crd import Sharing
from shared.crd_checkpoint import Checkpoint
from shared.crd_layout import SharingLayout, sharing_layout
from shared.features import N_FEATURES
from shared.layout import N_LEGS

N_HEAD_OUT = 4  # force (3) + contact logit (1)


class GroupedLinear(nn.Module):
    """S independent linear layers applied to (S, B, in) -> (S, B, out)."""

    def __init__(self, n_groups: int, n_in: int, n_out: int, gen: torch.Generator) -> None:
        super().__init__()
        bound = 1.0 / math.sqrt(n_in)  # nn.Linear's default init, per group
        w = (torch.rand(n_groups, n_in, n_out, generator=gen) * 2 - 1) * bound
        b = (torch.rand(n_groups, 1, n_out, generator=gen) * 2 - 1) * bound
        self.weight = nn.Parameter(w)
        self.bias = nn.Parameter(b)

    def forward(self, x: Tensor) -> Tensor:
        """(S, B, in) -> (S, B, out)."""
        return torch.baddbmm(self.bias, x, self.weight)


@dataclass(frozen=True)
class CrdOutput:
    """Network outputs for N samples (BODY frame)."""

    force_body_n: Tensor  # (N, 4, 3) F_i before multiplying by C_i
    contact_logit: Tensor  # (N, 4)
    contact_prob: Tensor  # (N, 4) C_i = sigmoid(logit)
    leg_residual_rad_s2: Tensor  # (N, 4, 3) leg i's share I⁻¹ (d_i × C_i F_i)
    residual_rad_s2: Tensor  # (N, 3) I⁻¹ Σ C_i d_i × F_i


class CrdNetwork(nn.Module):
    """Per-leg subnetworks, heads, and the physics layer that turns forces into ω̇_res."""

    feat_mean: Tensor  # (S, N_FEATURES) buffers, see __init__
    feat_std: Tensor
    force_scale: Tensor  # () newtons per unit of force-head output
    in_sign: Tensor  # (4, N_FEATURES) mirroring of the right legs' features (not saved)
    out_sign: Tensor  # (4, 3) mirroring of the right legs' forces back (not saved)

    def __init__(
        self,
        *,
        hidden: tuple[int, ...] = (64, 128, 512, 64),
        sharing: Sharing = "mirror",
        force_scale_n: float = 16.0,
        feat_mean: np.ndarray | None = None,
        feat_std: np.ndarray | None = None,
        seed: int = 0,
    ) -> None:
        super().__init__()
        self.hidden = tuple(hidden)
        self.sharing: Sharing = sharing
        self.layout: SharingLayout = sharing_layout(sharing)
        s = self.layout.n_subnets
        gen = torch.Generator().manual_seed(seed)
        dims = (N_FEATURES, *self.hidden)
        self.trunk = nn.ModuleList(GroupedLinear(s, a, b, gen) for a, b in itertools.pairwise(dims))
        self.force_head = GroupedLinear(s, dims[-1], 3, gen)
        self.contact_head = GroupedLinear(s, dims[-1], 1, gen)
        mean = np.zeros((s, N_FEATURES)) if feat_mean is None else feat_mean
        std = np.ones((s, N_FEATURES)) if feat_std is None else feat_std
        self.register_buffer("feat_mean", torch.as_tensor(mean, dtype=torch.float32).clone())
        self.register_buffer("feat_std", torch.as_tensor(std, dtype=torch.float32).clone())
        self.register_buffer("force_scale", torch.tensor(float(force_scale_n)))
        in_sign = torch.as_tensor(self.layout.input_signs(), dtype=torch.float32)
        out_sign = torch.as_tensor(self.layout.force_signs(), dtype=torch.float32)
        self.register_buffer("in_sign", in_sign, persistent=False)
        self.register_buffer("out_sign", out_sign, persistent=False)

    def _to_groups(self, x: Tensor) -> Tensor:
        """(N, 4, k) -> (S, N * L, k), legs of one subnet contiguous."""
        n, k = x.shape[0], x.shape[-1]
        s, ell = self.layout.n_subnets, self.layout.legs_per_subnet
        return x.reshape(n, s, ell, k).transpose(0, 1).reshape(s, n * ell, k)

    def _from_groups(self, y: Tensor, n: int) -> Tensor:
        """(S, N * L, k) -> (N, 4, k)."""
        s, ell = self.layout.n_subnets, self.layout.legs_per_subnet
        k = y.shape[-1]
        return y.reshape(s, n, ell, k).transpose(0, 1).reshape(n, N_LEGS, k)

    def embed(self, features: Tensor) -> Tensor:
        """(N, 4, 21) raw features -> (S, N * L, hidden[-1]) shared embedding."""
        x = self._to_groups(features * self.in_sign)
        h = (x - self.feat_mean[:, None, :]) / self.feat_std[:, None, :]
        for layer in self.trunk:
            h = torch.relu(layer(h))
        return h

    def forward(self, features: Tensor, lever_m: Tensor, inertia_inv: Tensor) -> CrdOutput:
        """Predict per-leg F, C and the residual for N samples.

        Args:
            features: (N, 4, 21) raw per-leg features (shared.features layout).
            lever_m: (N, 4, 3) d_i, CoM to contact point, BODY frame [m].
            inertia_inv: (N, 3, 3) inverse whole-body inertia about the CoM, BODY axes.
        """
        n = features.shape[0]
        h = self.embed(features)
        force = self._from_groups(self.force_head(h), n) * (self.out_sign * self.force_scale)
        logit = self._from_groups(self.contact_head(h), n)[..., 0]
        prob = torch.sigmoid(logit)
        torque = torch.linalg.cross(lever_m, force * prob[..., None], dim=-1)  # (N, 4, 3)
        per_leg = torch.einsum("nij,nlj->nli", inertia_inv, torque)
        return CrdOutput(force, logit, prob, per_leg, per_leg.sum(dim=1))

    def freeze_contact_head(self) -> None:
        """Freeze the contact head (the paper's transfer learning); the trunk still trains."""
        self.contact_head.requires_grad_(False)

    def freeze_trunk_layers(self, n_layers: int) -> None:
        """Freeze the first ``n_layers`` hidden layers (fine-tuning on little data)."""
        if n_layers > len(self.trunk):
            raise ValueError(
                f"{n_layers} trunk layers to freeze; the network has {len(self.trunk)}"
            )
        for layer in self.trunk[:n_layers]:
            layer.requires_grad_(False)


def network_arrays(net: CrdNetwork) -> dict[str, np.ndarray]:
    """The network's persistent tensors as float32 arrays, named as in a checkpoint."""
    return {k: v.detach().cpu().numpy().astype(np.float32) for k, v in net.state_dict().items()}


def network_from_checkpoint(ckpt: Checkpoint) -> CrdNetwork:
    """Rebuild the torch network of a (validated) checkpoint, e.g. for ``train --init``."""
    net = CrdNetwork(
        hidden=ckpt.hidden,
        sharing=ckpt.sharing,
        force_scale_n=float(ckpt.arrays["force_scale"]),
        feat_mean=ckpt.arrays["feat_mean"],
        feat_std=ckpt.arrays["feat_std"],
    )
    state = {k: torch.as_tensor(v) for k, v in ckpt.arrays.items()}
    net.load_state_dict(state, strict=True)
    return net
