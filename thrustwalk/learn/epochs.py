"""Training the CRD network: normalisation, Adam with cosine decay, early stopping on val.

Deterministic for a given seed and thread count: weights are initialised from a seeded
generator, batches are drawn from a seeded permutation, and torch runs with deterministic
algorithms. The best-on-validation weights are kept (early stopping with ``patience``).

Normalisation (stored in the checkpoint):
* features: per subnet, mean and std of the (mirrored) training features, the std floored at
  :data:`STD_FLOOR` so a constant feature (e.g. thrust in legs-only data) cannot explode;
* forces: the force head's output is multiplied by ``force_scale_n`` = m g / 4 (the mean
  stance load of one leg), so the last layer works at O(1);
* targets: L_GRF divides each axis by the RMS of the training residual target (loss.py).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
import torch
from torch import Tensor

from shared.config.crd import CrdNetConfig, CrdTrainConfig, TargetScale
from shared.features import FEATURE_SLOTS, N_FEATURES
from thrustwalk.learn.dataset import Samples
from thrustwalk.learn.loss import LossTerms, crd_loss, swing_jacobian_loss
from thrustwalk.learn.network import CrdNetwork

FloatArray = npt.NDArray[np.float64]
#: Minimum feature std: positions [m] 5 mm, everything else 0.01 in its unit (rad, rad/s, m/s,
#: N, N m).
STD_FLOOR = np.full(N_FEATURES, 0.01)
for _slot in ("foot_pos", "prop_pos"):
    STD_FLOOR[FEATURE_SLOTS[_slot][0]] = 0.005
_THRUST = FEATURE_SLOTS["thrust"][0]


@dataclass
class Tensors:
    """Samples as float32 tensors (labels None when absent)."""

    features: Tensor
    lever: Tensor
    inertia_inv: Tensor
    target: Tensor
    contact: Tensor | None

    def __len__(self) -> int:
        return int(self.features.shape[0])

    def batch(self, idx: Tensor) -> Tensors:
        """Rows ``idx``."""
        c = None if self.contact is None else self.contact[idx]
        return Tensors(
            self.features[idx], self.lever[idx], self.inertia_inv[idx], self.target[idx], c
        )


def to_tensors(s: Samples) -> Tensors:
    """float32 tensors of ``s``."""

    def t(a: FloatArray) -> Tensor:
        return torch.as_tensor(np.ascontiguousarray(a), dtype=torch.float32)

    contact = None if s.contact is None else t(s.contact)
    return Tensors(t(s.features), t(s.lever_m), t(s.inertia_inv), t(s.target), contact)


def feature_stats(net: CrdNetwork, features: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Per-subnet mean and floored std of mirrored (N, 4, F) features -> (S, F) each."""
    layout = net.layout
    x = features * layout.input_signs()
    grouped4 = x.reshape(x.shape[0], layout.n_subnets, layout.legs_per_subnet, -1)
    grouped = grouped4.transpose(1, 0, 2, 3).reshape(layout.n_subnets, -1, x.shape[-1])
    mean = grouped.mean(axis=1)
    std = np.maximum(grouped.std(axis=1), STD_FLOOR)
    return mean, std


def target_scale(target: FloatArray, mode: TargetScale = "per_axis") -> FloatArray:
    """(3,) L_GRF's divisor (``crd.train.target_scale``), floored at 1e-3 rad/s².

    ``per_axis``: each axis's RMS of the residual target; ``common``: the RMS over all three
    axes, repeated (then ‖err / σ‖² is the paper's ‖err‖² / σ²).
    """
    ms = np.mean(target * target, axis=0)
    if mode == "common":
        ms = np.full(3, np.mean(ms))
    return np.asarray(np.maximum(np.sqrt(ms), 1e-3))


@dataclass
class TrainResult:
    """The kept network, the epoch it is from (with its val loss), and the loss history."""

    net: CrdNetwork
    best_epoch: int
    best_val: float
    history: list[dict[str, float]] = field(default_factory=list)
    stopped_early: bool = False


def _evaluate(
    net: CrdNetwork, data: Tensors, scale: Tensor, cfg: CrdTrainConfig, use_contact: bool
) -> dict[str, float]:
    net.eval()
    sums = dict.fromkeys(_TERMS, 0.0)
    with torch.no_grad():
        for start in range(0, len(data), 8192):
            b = data.batch(torch.arange(start, min(start + 8192, len(data))))
            _accumulate(sums, _loss(net, b, scale, cfg, use_contact), len(b))
    return {k: v / max(len(data), 1) for k, v in sums.items()}


_TERMS = ("total", "grf", "contact", "swing")


def _accumulate(sums: dict[str, float], terms: LossTerms, weight: int) -> None:
    """Add ``weight`` times each (detached) term to ``sums``; absent terms add 0."""
    for name in _TERMS:
        value: Tensor | None = getattr(terms, name)
        if value is not None:
            sums[name] += float(value.detach()) * weight


def _raised_thrust(features: Tensor, delta_n: float) -> Tensor:
    """``features`` with every leg's thrust feature raised by ``delta_n`` newtons."""
    raised = features.clone()
    raised[..., _THRUST] += delta_n
    return raised


def _loss(
    net: CrdNetwork, b: Tensors, scale: Tensor, cfg: CrdTrainConfig, use_contact: bool
) -> LossTerms:
    out = net(b.features, b.lever, b.inertia_inv)
    label = b.contact if use_contact else None
    swing = None
    if label is not None and cfg.swing_jacobian_weight > 0.0:
        raised = net(_raised_thrust(b.features, cfg.swing_jacobian_delta_n), b.lever, b.inertia_inv)
        swing = swing_jacobian_loss(
            out.leg_residual_rad_s2, raised.leg_residual_rad_s2, label, scale
        )
    return crd_loss(
        residual_pred=out.residual_rad_s2,
        residual_target=b.target,
        target_scale=scale,
        contact_logit=out.contact_logit,
        contact_label=label,
        alpha=cfg.alpha,
        swing=swing,
        swing_weight=cfg.swing_jacobian_weight,
    )


def _ema_update(average: CrdNetwork, net: CrdNetwork, decay: float) -> None:
    """``average <- decay * average + (1 - decay) * net``, parameter by parameter."""
    with torch.no_grad():
        for a, p in zip(average.parameters(), net.parameters(), strict=True):
            a.lerp_(p, 1.0 - decay)


def train_network(
    train: Samples,
    val: Samples,
    *,
    cfg: CrdTrainConfig,
    net_cfg: CrdNetConfig,
    force_scale_n: float,
    init: CrdNetwork | None = None,
    freeze_contact: bool = False,
    on_epoch: Callable[[dict[str, float]], None] | None = None,
) -> tuple[TrainResult, FloatArray]:
    """Train on ``train``, stop early on ``val``; return the result and the target scale used.

    With ``cfg.keep == "last"`` the whole schedule runs and the final weights are kept.

    With ``init`` the network starts from those weights and keeps their feature
    normalisation; with ``freeze_contact`` the contact head is frozen and only L_GRF trains;
    ``cfg.frozen_trunk_layers`` keeps the first trunk layers of ``init`` as they are.
    """
    torch.manual_seed(cfg.seed)
    torch.set_num_threads(cfg.threads)
    torch.use_deterministic_algorithms(True)
    use_contact = not freeze_contact
    if use_contact and (train.contact is None or val.contact is None):
        raise ValueError(
            "the data has no contact labels (hardware?): fine-tune a trained model with "
            "--init FILE --freeze-contact"
        )
    if init is not None:
        net = copy.deepcopy(init)
    else:
        net = CrdNetwork(
            hidden=net_cfg.hidden,
            sharing=net_cfg.sharing,
            force_scale_n=force_scale_n,
            seed=cfg.seed,
        )
        mean, std = feature_stats(net, train.features)
        net.feat_mean.copy_(torch.as_tensor(mean))
        net.feat_std.copy_(torch.as_tensor(std))
    if freeze_contact:
        net.freeze_contact_head()
    if cfg.frozen_trunk_layers:
        if init is None:
            raise ValueError("crd.train.frozen_trunk_layers fine-tunes a trained model: --init")
        net.freeze_trunk_layers(cfg.frozen_trunk_layers)
    scale_np = target_scale(train.target, cfg.target_scale)
    scale = torch.as_tensor(scale_np, dtype=torch.float32)
    tr, va = to_tensors(train), to_tensors(val)
    params = [p for p in net.parameters() if p.requires_grad]
    opt = torch.optim.AdamW(params, lr=cfg.lr, weight_decay=cfg.weight_decay)
    gen = torch.Generator().manual_seed(cfg.seed)
    # the weights that are judged and kept: the raw ones, or their moving average
    judged = copy.deepcopy(net) if cfg.ema_decay is not None else net
    best = _evaluate(judged, va, scale, cfg, use_contact)["total"]
    result = TrainResult(copy.deepcopy(judged), 0, best)
    since_best = 0
    for epoch in range(1, cfg.max_epochs + 1):
        lr = cfg.lr_min + 0.5 * (cfg.lr - cfg.lr_min) * (
            1 + math.cos(math.pi * (epoch - 1) / cfg.max_epochs)
        )
        for group in opt.param_groups:
            group["lr"] = lr
        net.train()
        perm = torch.randperm(len(tr), generator=gen)
        run = dict.fromkeys(_TERMS, 0.0)
        for start in range(0, len(tr), cfg.batch_size):
            b = tr.batch(perm[start : start + cfg.batch_size])
            terms = _loss(net, b, scale, cfg, use_contact)
            opt.zero_grad(set_to_none=True)
            terms.total.backward()  # type: ignore[no-untyped-call]
            torch.nn.utils.clip_grad_norm_(params, cfg.grad_clip)
            opt.step()
            if cfg.ema_decay is not None:
                _ema_update(judged, net, cfg.ema_decay)
            _accumulate(run, terms, len(b))
        v = _evaluate(judged, va, scale, cfg, use_contact)
        row = {
            "epoch": float(epoch),
            "lr": lr,
            **{f"train_{k}": x / len(tr) for k, x in run.items()},
        }
        row.update({f"val_{k}": x for k, x in v.items()})
        result.history.append(row)
        if cfg.keep == "last":
            result.net, result.best_epoch, result.best_val = judged, epoch, v["total"]
        elif v["total"] < best:
            best, since_best = v["total"], 0
            result.net, result.best_epoch, result.best_val = copy.deepcopy(judged), epoch, best
        else:
            since_best += 1
        if on_epoch is not None:
            on_epoch(row)
        if since_best >= cfg.patience:
            result.stopped_early = True
            break
    result.net.eval()
    return result, scale_np
