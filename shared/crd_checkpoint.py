"""The CRD checkpoint file: weights as plain arrays + JSON metadata, in one ``.npz`` (no torch).

Why not ``torch.save``: the crd service must not need torch (startup time, 300 MB per process)
and must not unpickle; ``np.load(allow_pickle=False)`` reads only arrays. The metadata is a
UTF-8 JSON document stored as a uint8 array under ``__meta__``, typed by shared/crd_meta.py.

Arrays (S = subnets, see shared/crd_layout.py): ``trunk.{k}.weight`` (S, in, out),
``trunk.{k}.bias`` (S, 1, out), ``force_head.*`` (out 3), ``contact_head.*`` (out 1),
``feat_mean`` / ``feat_std`` (S, N_FEATURES), ``force_scale`` ().

Loading checks ``format``, ``format_version`` and ``feature_layout_version`` first, then
decodes the whole document (an error names the bad field by its JSON path), then checks every
array against ``net`` (``hidden``, ``sharing``). The rest is the model's provenance.

An ensemble (services/crd/model.py) is one file too: its metadata (an
:class:`~shared.crd_meta.EnsembleMeta`) has ``ensemble`` (the list of its members' metadata
documents) instead of ``net``, and member k's arrays are stored under ``m{k}/`` + the names
above. Loading returns it as a :class:`Checkpoint` with no arrays of its own and ``members``
set.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import msgspec
import numpy as np
import numpy.typing as npt
from msgspec import UNSET, UnsetType

from shared.config.crd import Sharing
from shared.crd_layout import sharing_layout
from shared.crd_meta import (
    FORMAT,
    FORMAT_VERSION,
    CheckpointMeta,
    EnsembleMeta,
    NetSpec,
    NetworkMeta,
)
from shared.features import FEATURE_LAYOUT_VERSION, N_FEATURES

META_KEY = "__meta__"
_T = TypeVar("_T")


class CheckpointError(RuntimeError):
    """A checkpoint is missing, unreadable or incompatible; the message says what to do."""


@dataclass
class Checkpoint:
    """Arrays by name and the metadata document (an ensemble's: with its members')."""

    arrays: dict[str, npt.NDArray[np.float32]]
    meta: CheckpointMeta  # EnsembleMeta exactly when ``members`` is set
    members: tuple[Checkpoint, ...] = ()  # an ensemble's networks (then ``arrays`` is empty)

    @property
    def model_id(self) -> str:
        """A short name for logs and CrdPrediction.model_id."""
        return "unnamed" if isinstance(self.meta.model_id, UnsetType) else self.meta.model_id

    @property
    def net(self) -> NetSpec:
        """The network's architecture; an ensemble has none of its own (read its members)."""
        if not isinstance(self.meta, NetworkMeta):
            raise CheckpointError(f"{self.model_id} is an ensemble: its members have a net each")
        return self.meta.net

    @property
    def hidden(self) -> tuple[int, ...]:
        """Hidden layer widths."""
        return tuple(int(h) for h in self.net.hidden)

    @property
    def sharing(self) -> Sharing:
        """The sharing mode."""
        return self.net.sharing


def weights_digest(arrays: dict[str, npt.NDArray[np.float32]]) -> str:
    """sha256 of the arrays (names, shapes, float32 bytes), hex: tells two models apart."""
    h = hashlib.sha256()
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name], dtype=np.float32)
        h.update(f"{name}:{a.shape}\n".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def encode_meta(ckpt: Checkpoint) -> bytes:
    """The metadata document of ``ckpt`` as stored: sorted keys, one space indent, UNSET
    fields left out (``json.dumps``, as ever: it also writes a NaN loss as ``NaN``)."""
    _check_kind(ckpt, "checkpoint")
    doc: dict[str, Any] = msgspec.to_builtins(ckpt.meta)
    if ckpt.members:
        doc["ensemble"] = [msgspec.to_builtins(m.meta) for m in ckpt.members]
    return json.dumps(doc, indent=1, sort_keys=True).encode()


def save_checkpoint(path: Path, ckpt: Checkpoint) -> None:
    """Write ``ckpt`` to ``path`` (compressed npz); creates the parent directory."""
    blob = np.frombuffer(encode_meta(ckpt), dtype=np.uint8)
    arrays: dict[str, Any] = dict(ckpt.arrays)
    for k, member in enumerate(ckpt.members):
        arrays.update({f"m{k}/{name}": a for name, a in member.arrays.items()})
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays[META_KEY] = blob
    with path.open("wb") as f:
        np.savez_compressed(f, **arrays)


class _Header(msgspec.Struct, frozen=True, kw_only=True):
    """The keys read before anything else, as whatever they hold (checked by value)."""

    format: object = None
    format_version: object = None
    feature_layout_version: object = None
    ensemble: tuple[_Header, ...] | UnsetType = UNSET


class _EnsembleFile(EnsembleMeta, frozen=True, kw_only=True):
    """An ensemble's stored document: its metadata and its members'."""

    ensemble: tuple[NetworkMeta, ...]


def _convert(doc: object, type_: type[_T], where: str) -> _T:
    try:
        return msgspec.convert(doc, type_)
    except msgspec.ValidationError as err:
        raise CheckpointError(f"{where}: bad metadata: {err}") from err


def decode_meta(
    text: bytes | str, where: str = "checkpoint"
) -> tuple[CheckpointMeta, tuple[NetworkMeta, ...]]:
    """A stored metadata document as its struct, and an ensemble's members' (else ``()``).

    The format is checked before the rest is read, so a file of another format or feature
    layout says so rather than which of its fields do not fit. ``json.loads`` parses (it
    reads the ``NaN`` and ``Infinity`` that ``json.dumps`` writes), ``msgspec.convert``
    types; an error names the field by its path (``$.ensemble[1].net.hidden[0]``).
    """
    try:
        doc = json.loads(text)
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise CheckpointError(f"{where}: corrupt metadata ({err})") from err
    if not isinstance(doc, dict):
        raise CheckpointError(f"{where}: metadata is not a JSON object")
    header = _convert(doc, _Header, where)
    _check_format(header.format, header.format_version, header.feature_layout_version, where)
    if isinstance(header.ensemble, UnsetType):
        return _convert(doc, NetworkMeta, where), ()
    if not header.ensemble:
        raise CheckpointError(f"{where}: 'ensemble' must be a non-empty list of member metadata")
    for k, m in enumerate(header.ensemble):
        _check_format(m.format, m.format_version, m.feature_layout_version, f"{where} member {k}")
    stored = _convert(doc, _EnsembleFile, where)
    meta = EnsembleMeta(**{f: getattr(stored, f) for f in EnsembleMeta.__struct_fields__})
    return meta, stored.ensemble


def _split_members(
    arrays: dict[str, npt.NDArray[np.float32]],
    meta: CheckpointMeta,
    member_metas: tuple[NetworkMeta, ...],
    where: str,
) -> Checkpoint:
    """An ensemble file's arrays and metadata as a Checkpoint with ``members``."""
    members = []
    for k, member_meta in enumerate(member_metas):
        prefix = f"m{k}/"
        mine = {n[len(prefix) :]: a for n, a in arrays.items() if n.startswith(prefix)}
        members.append(Checkpoint(mine, member_meta))
    prefixes = tuple(f"m{k}/" for k in range(len(member_metas)))
    stray = [n for n in arrays if not n.startswith(prefixes)]
    if stray:
        raise CheckpointError(f"{where}: arrays {sorted(stray)} belong to no ensemble member")
    return Checkpoint({}, meta, tuple(members))


def load_checkpoint(path: Path) -> Checkpoint:
    """Read and validate a checkpoint; raise :class:`CheckpointError` with a clear reason."""
    hint = (
        "make one with `thrustwalk collect --episodes N --out DIR` then "
        "`thrustwalk train --data DIR --out FILE`, or point crd.checkpoint at an existing file"
    )
    if not path.is_file():
        raise CheckpointError(f"CRD checkpoint {path} does not exist; {hint}")
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: np.asarray(z[k]) for k in z.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as err:
        raise CheckpointError(f"CRD checkpoint {path} is not readable ({err}); {hint}") from err
    if META_KEY not in data:
        raise CheckpointError(f"{path}: no metadata: not a thrustwalk CRD checkpoint; {hint}")
    meta, member_metas = decode_meta(data.pop(META_KEY).tobytes(), str(path))
    arrays = {k: v.astype(np.float32) for k, v in data.items()}
    ckpt = (
        _split_members(arrays, meta, member_metas, str(path))
        if member_metas
        else Checkpoint(arrays, meta)
    )
    validate(ckpt, str(path))
    return ckpt


def validate(ckpt: Checkpoint, where: str = "checkpoint") -> None:
    """Check format, feature layout version and every array shape against the metadata (for
    an ensemble: its own format, then each member's)."""
    meta = ckpt.meta
    _check_format(meta.format, meta.format_version, meta.feature_layout_version, where)
    _check_kind(ckpt, where)
    if not ckpt.members:
        _validate_network(ckpt, where)
        return
    if ckpt.arrays:
        raise CheckpointError(f"{where}: an ensemble has no arrays of its own")
    for k, member in enumerate(ckpt.members):
        validate(member, f"{where} member {k}")


def _check_kind(ckpt: Checkpoint, where: str) -> None:
    """An ensemble's metadata is an EnsembleMeta and its members are single networks."""
    if bool(ckpt.members) != isinstance(ckpt.meta, EnsembleMeta):
        kind = "an ensemble" if ckpt.members else "a single network"
        raise CheckpointError(f"{where}: {kind} with {type(ckpt.meta).__name__} metadata")
    if any(m.members for m in ckpt.members):
        raise CheckpointError(f"{where}: an ensemble member must be a single network")


def _check_format(fmt: object, fmt_version: object, layout_version: object, where: str) -> None:
    if fmt != FORMAT or fmt_version != FORMAT_VERSION:
        raise CheckpointError(
            f"{where}: format {fmt!r} v{fmt_version}, this code reads {FORMAT!r} v{FORMAT_VERSION}"
        )
    if layout_version != FEATURE_LAYOUT_VERSION:
        raise CheckpointError(
            f"{where}: trained with feature layout v{layout_version}, this code builds "
            f"v{FEATURE_LAYOUT_VERSION} (shared/features.py); retrain with `thrustwalk train`"
        )


def _validate_network(ckpt: Checkpoint, where: str) -> None:
    try:
        s = sharing_layout(ckpt.sharing).n_subnets
        dims = (N_FEATURES, *ckpt.hidden)
    except (KeyError, TypeError, ValueError) as err:
        raise CheckpointError(f"{where}: bad 'net' metadata ({err!r})") from err
    expected: dict[str, tuple[int, ...]] = {
        "feat_mean": (s, N_FEATURES),
        "feat_std": (s, N_FEATURES),
        "force_scale": (),
        "force_head.weight": (s, dims[-1], 3),
        "force_head.bias": (s, 1, 3),
        "contact_head.weight": (s, dims[-1], 1),
        "contact_head.bias": (s, 1, 1),
    }
    for k, (a, b) in enumerate(itertools.pairwise(dims)):
        expected[f"trunk.{k}.weight"] = (s, a, b)
        expected[f"trunk.{k}.bias"] = (s, 1, b)
    for name, shape in expected.items():
        arr = ckpt.arrays.get(name)
        if arr is None:
            raise CheckpointError(f"{where}: array {name!r} missing")
        if arr.shape != shape:
            raise CheckpointError(f"{where}: {name} has shape {arr.shape}, expected {shape}")
        if not np.all(np.isfinite(arr)):
            raise CheckpointError(f"{where}: {name} holds NaN or Inf")
    extra = set(ckpt.arrays) - set(expected)
    if extra:
        raise CheckpointError(f"{where}: unexpected arrays {sorted(extra)}")


def resolve_checkpoint_path(text: str, configs_dir: Path) -> Path:
    """``crd.checkpoint`` as a path: absolute as given; relative to the repo root (the parent
    of the configs directory), or else to the working directory if only that exists."""
    p = Path(text)
    if p.is_absolute():
        return p
    repo = configs_dir.resolve().parent / p
    return repo if repo.exists() or not p.exists() else p.resolve()


def random_checkpoint(
    hidden: tuple[int, ...] = (64, 128, 512, 64), sharing: str = "shared", seed: int = 0
) -> Checkpoint:
    """An untrained checkpoint (nn.Linear-style uniform init) for benches and tests, no torch."""
    mode: Sharing = msgspec.convert(sharing, Sharing)  # a ValidationError names the modes
    rng = np.random.default_rng(seed)
    s = sharing_layout(mode).n_subnets
    dims = (N_FEATURES, *hidden)

    def layer(n_in: int, n_out: int) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]:
        bound = 1.0 / np.sqrt(n_in)
        w = rng.uniform(-bound, bound, (s, n_in, n_out)).astype(np.float32)
        return w, rng.uniform(-bound, bound, (s, 1, n_out)).astype(np.float32)

    arrays: dict[str, npt.NDArray[np.float32]] = {}
    for k, (a, b) in enumerate(itertools.pairwise(dims)):
        arrays[f"trunk.{k}.weight"], arrays[f"trunk.{k}.bias"] = layer(a, b)
    arrays["force_head.weight"], arrays["force_head.bias"] = layer(dims[-1], 3)
    arrays["contact_head.weight"], arrays["contact_head.bias"] = layer(dims[-1], 1)
    arrays["feat_mean"] = np.zeros((s, N_FEATURES), dtype=np.float32)
    arrays["feat_std"] = np.ones((s, N_FEATURES), dtype=np.float32)
    arrays["force_scale"] = np.asarray(16.0, dtype=np.float32)
    meta = NetworkMeta(
        model_id=f"random-{mode}-s{seed}", net=NetSpec(hidden=tuple(hidden), sharing=mode)
    )
    return Checkpoint(arrays, meta)
