"""Contact Residual Dynamics: the crd service, its network, training and data collection.

Values are those of ``configs/crd/default.yaml`` (which says why). ``crd.checkpoint`` is what the
service loads; ``crd.net``, ``crd.train``, ``crd.data`` and ``crd.collect`` are read by
``thrustwalk train`` / ``collect`` / ``eval offline`` and can be overridden with ``--set``
like any field (``--set crd.train.alpha=0.2``).
"""

from __future__ import annotations

from typing import Annotated, Literal

import msgspec

from shared.config.base import Config, ContactSource

Positive = Annotated[float, msgspec.Meta(gt=0.0)]
NonNegative = Annotated[float, msgspec.Meta(ge=0.0)]
Fraction = Annotated[float, msgspec.Meta(ge=0.0, le=1.0)]
Range = tuple[float, float]
Sharing = Literal["mirror", "separate", "shared"]
TargetScale = Literal["per_axis", "common"]
Keep = Literal["best_val", "last"]


class CrdNetConfig(Config, frozen=True, kw_only=True):
    """The per-leg subnetwork: 24 -> hidden... (ReLU) -> force (3) + contact (1, sigmoid).

    ``sharing``: ``shared`` = one subnet for all four legs, the right legs' features mirrored
    into their left twins' frame (default; models/README.md says why); ``mirror`` = one subnet
    for the front pair and one for the rear pair, right legs mirrored; ``separate`` = four
    independent subnets.
    """

    hidden: tuple[int, ...] = (64, 128, 512, 64)
    sharing: Sharing = "shared"


class CrdTrainConfig(Config, frozen=True, kw_only=True):
    """Optimisation: L = (1 - alpha) L_GRF + alpha L_contact, AdamW, early stopping on val."""

    seed: Annotated[int, msgspec.Meta(ge=0)] = 0
    alpha: Fraction = 0.1
    lr: Positive = 1e-3
    lr_min: NonNegative = 1e-5  # cosine decay from lr to lr_min over max_epochs
    weight_decay: NonNegative = 0.0  # AdamW (decoupled)
    batch_size: Annotated[int, msgspec.Meta(ge=1)] = 512
    max_epochs: Annotated[int, msgspec.Meta(ge=1)] = 60
    patience: Annotated[int, msgspec.Meta(ge=1)] = 25  # epochs without val improvement
    # Which weights are saved: "best_val" = the epoch with the lowest val loss (early stopping);
    # "last" = the end of a fixed max_epochs schedule (val only reported), for data whose val
    # loss is dominated by a few out-of-range episodes and turns upward long before the fit ends
    keep: Keep = "best_val"
    grad_clip: Positive = 10.0
    split: tuple[Fraction, Fraction, Fraction] = (0.7, 0.15, 0.15)  # train/val/test episodes
    split_seed: Annotated[int, msgspec.Meta(ge=0)] = 0
    # L_GRF's per-axis divisor: "per_axis" = each axis's training RMS (the three axes weigh the
    # same); "common" = one RMS over all three (the paper's plain squared norm, up to a constant,
    # so roll, with the largest ω̇, weighs most). Both give L_GRF ≈ 3 for a zero predictor.
    target_scale: TargetScale = "per_axis"
    threads: Annotated[int, msgspec.Meta(ge=1)] = 1  # torch CPU threads (1: no oversubscription)
    # Exponential moving average of the weights, updated every optimiser step; when set, the
    # average is what is validated, early-stopped and saved (null: the raw weights)
    ema_decay: Annotated[float, msgspec.Meta(gt=0.0, lt=1.0)] | None = None
    # β of L_swing (thrustwalk/learn/loss.py): a leg out of contact has no ground reaction, so its
    # share of ω̇_res must not move with its thrust; 0 = off (on: one more forward pass)
    swing_jacobian_weight: NonNegative = 10.0
    swing_jacobian_delta_n: Positive = 4.0  # δ, the thrust step it is measured over [N]
    # Fine-tuning (train --init) only: the first n trunk layers keep their weights. 0 = the
    # paper's transfer (only the contact head is frozen); all of them = only the force head
    # learns, and the shared embedding, so the contact head's output, stays as trained
    frozen_trunk_layers: Annotated[int, msgspec.Meta(ge=0)] = 0


class CrdDataConfig(Config, frozen=True, kw_only=True):
    """How recordings become samples (see thrustwalk/learn/dataset.py for the alignment)."""

    nominal_rotor_drag: bool = True  # ω̇_nominal includes the rotor drag torque (as the MPC)
    # The nominal thrust model the target is taken against (must equal mpc.crd.moment_reference):
    # "com" the paper's free body, "support" pinned under the feet in contact (the nominal MPC's).
    moment_reference: Literal["com", "support"] = "support"
    # The feet that nominal stands on (must equal mpc.model.contacts); checkpoints made before
    # this field took the ground truth.
    nominal_contacts: ContactSource = "all_down"
    fall_tilt_rad: Positive = 0.8  # samples after |roll| or |pitch| first exceed this are dropped
    # A recording that exceeds fall_tilt_rad: "truncate" keeps its samples up to there; "drop"
    # keeps none, since the seconds before a fall (body and shins on the ground, legs folding)
    # are dynamics the per-foot residual cannot represent and dominate any loss they are in
    fallen: Literal["truncate", "drop"] = "truncate"
    stride_ticks: Annotated[int, msgspec.Meta(ge=1)] = 1  # keep every n-th control tick
    # Ground truth averaged over this many control ticks from t_k; null: the MPC's step mpc.dt_s
    target_window_ticks: Annotated[int, msgspec.Meta(ge=1)] | None = None
    # States at most this many ticks apart still form one sample interval (a realtime plant that
    # falls behind skips ticks, e.g. hardware; see thrustwalk/learn/dataset.py). 1: consecutive only
    max_tick_gap: Annotated[int, msgspec.Meta(ge=1)] = 1


class CrdCollectConfig(Config, frozen=True, kw_only=True):
    """The paper's randomisation for data collection (thrustwalk collect), per episode.

    Each episode draws (thrustwalk/learn/collect_plan.py): a gait from ``gaits`` (alternating), an
    initial base offset uniform in ``init_x_m`` x ``init_y_m``, a forward speed command, and
    ``n_pushes`` pushes along x or y (random sign and axis) with start, duration and magnitude
    uniform in their ranges, and a thrust-excitation seed.
    """

    duration_s: Positive = 8.0
    gaits: tuple[str, ...] = ("trot", "cat")
    controller: Literal["none", "nominal"] = "nominal"
    init_x_m: Range = (-0.05, 0.05)
    init_y_m: Range = (-0.05, 0.05)
    cmd_vx_m_s: Range = (0.0, 0.35)  # forward speed command (E3 cat 0.2, E4 trot 0.3 m/s)
    n_pushes: tuple[int, int] = (0, 2)  # inclusive range
    push_start_s: Range = (1.0, 6.5)
    push_duration_s: Range = (0.1, 0.6)
    push_force_n: Range = (5.0, 20.0)
    excitation_std_n: NonNegative = 4.0  # random thrust added to the MPC's, when supported
    excitation_hold_s: Positive = 0.05  # the excitation is piecewise constant over this
    extra_overrides: tuple[str, ...] = ()  # more --set KEY=VALUE for every episode


class CrdConfig(Config, frozen=True, kw_only=True):
    """Settings of the crd service and of the CRD tools."""

    checkpoint: str = "models/crd_default.npz"  # relative to the repo root (or absolute)
    net: CrdNetConfig = CrdNetConfig()
    train: CrdTrainConfig = CrdTrainConfig()
    data: CrdDataConfig = CrdDataConfig()
    collect: CrdCollectConfig = CrdCollectConfig()
