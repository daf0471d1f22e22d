"""The CRD checkpoint's metadata document, typed: what a model is and where it comes from.

shared/crd_checkpoint.py stores it as JSON next to the weights. The JSON layout is fixed by the
files already written: a field here is a key there, a nested struct a nested object, a tuple an
array; ``msgspec.to_builtins`` of a :data:`CheckpointMeta` and ``json.dumps`` give the stored
document back key for key, byte for byte (tests/unit/shared/test_crd_meta.py checks it on the
shipped model, and on a document from before the fields the config gained later).

``UNSET`` (``msgspec.UNSET``) marks a key the document does not have: an untrained checkpoint
(:func:`shared.crd_checkpoint.random_checkpoint`) has only the format, its id and ``net``; a
model trained before a field existed lacks that field. Absent keys stay absent when the
document is written back, so a loaded file is saved as it was (``UNSET`` is falsy).

Decoding ignores keys it does not know (a newer writer's provenance loads here); the fields
below cover every key that the writers of this format and feature layout have written.

Conventions: per-axis triples are (roll, pitch, yaw) of BODY-frame ω̇ or, for forces, BODY
(x, y, z); per-leg quadruples follow legs FL, FR, RL, RR; units are in the field names.
"""

from __future__ import annotations

import json
from typing import Any, Literal

import msgspec
from msgspec import UNSET, UnsetType

from shared.config.base import ContactSource
from shared.config.crd import CrdConfig, Keep, Sharing, TargetScale
from shared.features import FEATURE_LAYOUT_VERSION

FORMAT = "thrustwalk-crd"
FORMAT_VERSION = 1

Axes3 = tuple[float, float, float]  # roll, pitch, yaw (or BODY x, y, z)
Legs4 = tuple[float, float, float, float]  # FL, FR, RL, RR


class _Meta(msgspec.Struct, frozen=True, kw_only=True):
    """Base of every part of the document: frozen, keyword-only."""


class NetSpec(_Meta, frozen=True, kw_only=True):
    """The per-leg subnetwork (crd.net): what loading checks the arrays' shapes against."""

    hidden: tuple[int, ...]  # hidden layer widths, input side first
    sharing: Sharing  # which legs share a subnet (shared.config.crd.CrdNetConfig)


class Nominal(_Meta, frozen=True, kw_only=True):
    """The nominal model the residual target is taken against."""

    rotor_drag: bool  # ω̇_nominal includes the rotors' drag torque (as mpc.model.rotor_drag)


class EpisodeRecord(_Meta, frozen=True, kw_only=True):
    """One recording of the data set, as the split names it."""

    name: str  # episode name (file stem)
    sha256: str  # hex digest of the recording's content (thrustwalk/learn/episodes.py)
    gait: str  # the gait it was recorded with


class SplitRecord(_Meta, frozen=True, kw_only=True):
    """The episodes of each split role."""

    train: tuple[EpisodeRecord, ...]  # fitted on; the MPC calibration is measured here too
    val: tuple[EpisodeRecord, ...]  # early stopping
    test: tuple[EpisodeRecord, ...]  # held out: test_metrics


class SampleCounts(_Meta, frozen=True, kw_only=True):
    """Samples (one per kept control tick) per split role."""

    train: int
    val: int
    test: int


class DataBlock(_Meta, frozen=True, kw_only=True):
    """The data set a model was trained on and its split."""

    dir: str  # the data directory as given to ``thrustwalk train --data``
    hash: str  # hex sha256 over every episode's content hash (thrustwalk/learn/episodes.py)
    n_episodes: int  # episodes in the directory (all roles)
    n_samples: SampleCounts
    split: SplitRecord


# The three config records below are the crd.net / crd.train / crd.data sections as they were
# when the model was trained, field for field (shared/config/crd.py documents each field). They
# are not the config structs themselves: a field the config gained after this feature layout's
# first models is UNSET in theirs (and keeps meaning what those models ran with: the crd
# service reads an absent nominal_contacts as the sim's ground truth, the swing penalty did not
# exist), the config rejects unknown fields where a record must not, and a record keeps the
# value it holds instead of re-validating it against today's ranges.


class TrainConfigRecord(_Meta, frozen=True, kw_only=True):
    """crd.train as trained with (shared.config.crd.CrdTrainConfig)."""

    seed: int
    alpha: float  # weight of L_contact in the loss
    lr: float  # initial learning rate
    lr_min: float  # learning rate at the end of the cosine decay
    weight_decay: float  # AdamW decoupled weight decay
    batch_size: int  # samples per optimiser step
    max_epochs: int
    patience: int  # epochs without a val improvement before stopping
    keep: Keep | UnsetType = UNSET  # which weights were saved; absent: best_val
    grad_clip: float  # gradient norm clip
    split: tuple[float, float, float]  # train / val / test fraction of the episodes
    split_seed: int
    target_scale: TargetScale | UnsetType = UNSET  # L_GRF's divisor; absent: per_axis
    threads: int  # torch CPU threads
    ema_decay: float | None  # weight EMA decay per step; None: the raw weights
    swing_jacobian_weight: float | UnsetType = UNSET  # β of L_swing; absent: no such term
    swing_jacobian_delta_n: float | UnsetType = UNSET  # its thrust step δ [N]
    frozen_trunk_layers: int | UnsetType = UNSET  # fine-tuning: trunk layers kept; absent: 0


class DataConfigRecord(_Meta, frozen=True, kw_only=True):
    """crd.data as trained with (shared.config.crd.CrdDataConfig): the target's definition."""

    nominal_rotor_drag: bool  # ω̇_nominal includes the rotor drag torque
    moment_reference: Literal["com", "support"]  # where the nominal takes thrust torques
    nominal_contacts: ContactSource | UnsetType = UNSET  # feet the nominal stands on
    fall_tilt_rad: float  # samples after |roll| or |pitch| first exceed this are dropped
    fallen: Literal["truncate", "drop"] | UnsetType = UNSET  # a fallen recording's samples
    stride_ticks: int  # every n-th control tick kept
    target_window_ticks: int | None  # ω̇ averaged over this many ticks; None: the MPC step
    max_tick_gap: int | UnsetType = UNSET  # ticks apart that still make one sample interval


class TrainedConfig(_Meta, frozen=True, kw_only=True):
    """A trained network's crd sections (``config``)."""

    net: NetSpec  # crd.net (same fields as ``net``: the architecture asked for)
    train: TrainConfigRecord
    data: DataConfigRecord


class EnsembleConfig(_Meta, frozen=True, kw_only=True):
    """An ensemble's ``config``: the crd.data its members share (what its target is)."""

    data: DataConfigRecord


def trained_config(crd: CrdConfig) -> TrainedConfig:
    """The record of ``crd``'s net, train and data sections, as ``thrustwalk train`` stores it."""
    return msgspec.convert(
        {name: msgspec.to_builtins(getattr(crd, name)) for name in ("net", "train", "data")},
        TrainedConfig,
    )


class InitFrom(_Meta, frozen=True, kw_only=True):
    """The checkpoint a fine-tuned network started from (``train --init``)."""

    path: str
    model_id: str


class TrainResult(_Meta, frozen=True, kw_only=True):
    """How the optimisation ended."""

    best_epoch: int  # the epoch whose weights were kept (1-based)
    best_val_loss: float  # its validation loss (the loss of thrustwalk/learn/loss.py)
    epochs_run: int
    stopped_early: bool  # patience ran out before max_epochs


class EnsembleResult(_Meta, frozen=True, kw_only=True):
    """A fine-tuned ensemble's results: one per member, in member order."""

    members: tuple[TrainResult, ...]


class Versions(_Meta, frozen=True, kw_only=True):
    """The software that trained the network."""

    python: str
    torch: str
    numpy: str


class ThrustSensitivity(_Meta, frozen=True, kw_only=True):
    """Per-axis RMS of Δ(leg's share of ω̇_res) per N of its own thrust [rad/s² per N]."""

    in_contact: Axes3  # legs labelled in contact
    out_of_contact: Axes3  # legs labelled in swing (physics says 0)


class SampleMetrics(_Meta, frozen=True, kw_only=True):
    """Residual errors on one sample set (thrustwalk/learn/residual_error.py ``metrics``)."""

    n_samples: int
    axes: tuple[str, ...]  # the axis names of the triples below: roll, pitch, yaw
    rmse_nominal_rad_s2: Axes3  # RMSE of ω̇_true - ω̇_nominal
    rmse_crd_rad_s2: Axes3  # RMSE of ω̇_true - (ω̇_nominal + ω̇_res)
    reduction_pct: Axes3  # 100 (1 - crd / nominal)
    crd_better_all_axes: bool
    # the residual's physics fed the TRUE contact forces (when recorded)
    rmse_oracle_forces_rad_s2: Axes3 | UnsetType = UNSET
    contact_accuracy: float | UnsetType = UNSET  # fraction right at 0.5 (with labels)
    contact_accuracy_per_leg: Legs4 | UnsetType = UNSET
    force_rmse_n: Axes3 | UnsetType = UNSET  # C F - F_true per BODY axis [N]


class EvalMetrics(SampleMetrics, frozen=True, kw_only=True):
    """The held-out evaluation (``evaluate``): every sample, then the MPC's ticks only."""

    thrust_sensitivity_rad_s2_per_n: ThrustSensitivity | UnsetType = UNSET  # with labels
    mpc_ticks: SampleMetrics | UnsetType = UNSET  # tick % control_per_mpc == 0 only


class MpcCalibration(_Meta, frozen=True, kw_only=True):
    """The MPC's model-specific settings, measured on the model's training split
    (thrustwalk/learn/calibrate.py), and the measurements behind them."""

    trust_z: tuple[float, float]  # mpc.crd.trust_z: (z_full, z_zero) of feature_z_max
    residual_time_constant_s: float  # mpc.crd.residual_time_constant_s: τ [s]
    # percentiles of the per-sample max |z|, keyed p{q:g} for q in calibrate.Z_PERCENTILES (a
    # table over a setting of the measurement, not fixed fields); absent in one given by hand
    feature_z_percentiles: dict[str, float] | UnsetType = UNSET
    # (H + 1) rows: the target's autocorrelation at lags of j MPC steps per axis
    residual_autocorrelation: tuple[Axes3, ...] | UnsetType = UNSET


class _Document(_Meta, frozen=True, kw_only=True):
    """What every checkpoint's metadata has: its format (which loading checks first)."""

    format: str = FORMAT
    format_version: int = FORMAT_VERSION
    feature_layout_version: int = FEATURE_LAYOUT_VERSION  # shared.features layout of the inputs
    test_metrics: EvalMetrics | UnsetType = UNSET  # on the test split (finish_checkpoint)
    mpc: MpcCalibration | UnsetType = UNSET  # on the training split (finish_checkpoint)


class NetworkMeta(_Document, frozen=True, kw_only=True):
    """One network's metadata. Everything past ``net`` is provenance ``thrustwalk train``
    writes (UNSET in an untrained checkpoint)."""

    model_id: str | UnsetType = UNSET  # crd-{data hash[:8]}-s{seed}-{weights digest[:6]}
    net: NetSpec
    feature_names: tuple[str, ...] | UnsetType = UNSET  # the input layout, shared.features
    force_scale_n: float | UnsetType = UNSET  # the force head's output scale [N]
    target_scale_rad_s2: Axes3 | UnsetType = UNSET  # L_GRF's per-axis divisor [rad/s²]
    nominal: Nominal | UnsetType = UNSET
    target_window_ticks: int | UnsetType = UNSET  # the target is ω̇ averaged over this many
    control_dt_s: float | UnsetType = UNSET  # one control tick [s]
    config: TrainedConfig | UnsetType = UNSET
    data: DataBlock | UnsetType = UNSET
    init: InitFrom | UnsetType | None = UNSET  # None: trained from scratch
    freeze_contact: bool | UnsetType = UNSET  # the contact head was frozen (fine-tuning)
    result: TrainResult | UnsetType = UNSET
    # per epoch: epoch, lr and train_/val_ + each loss term (thrustwalk/learn/epochs.py). A
    # table whose columns follow the loss terms of the code that trained (train_swing came
    # later), so rows are keyed, not fixed fields
    history: tuple[dict[str, float], ...] | UnsetType = UNSET
    versions: Versions | UnsetType = UNSET
    command: tuple[str, ...] | UnsetType = UNSET  # the command line that trained it


class EnsembleMeta(_Document, frozen=True, kw_only=True):
    """An ensemble's own metadata (its members' are each a :class:`NetworkMeta`): what they
    share, and what ``thrustwalk ensemble`` measured of their mean."""

    model_id: str  # ens{n}-{data hash[:8]}-{digest of the member ids[:6]}
    data: DataBlock  # the members' common data set and split (member 0's block)
    member_ids: tuple[str, ...]
    config: EnsembleConfig
    nominal: Nominal
    target_window_ticks: int
    member_paths: tuple[str, ...] | UnsetType = UNSET  # the files it was built from
    result: EnsembleResult | UnsetType = UNSET  # when fine-tuned as an ensemble (train --init)


#: A checkpoint's metadata: one network's, or an ensemble's (the file says which).
CheckpointMeta = NetworkMeta | EnsembleMeta


def as_document(part: msgspec.Struct) -> dict[str, Any]:
    """``part`` of the metadata as the stored JSON holds it: objects as dicts, arrays as lists
    (``msgspec.to_builtins`` keeps tuples), UNSET fields left out; for printing it."""
    doc: dict[str, Any] = json.loads(json.dumps(msgspec.to_builtins(part)))
    return doc
