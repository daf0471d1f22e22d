"""The CRD checkpoint file: weights as plain arrays + JSON metadata, in one ``.npz`` (no torch).

Why not ``torch.save``: the crd service must not need torch (startup time, 300 MB per process)
and must not unpickle; ``np.load(allow_pickle=False)`` reads only arrays. The metadata is a
UTF-8 JSON document stored as a uint8 array under ``__meta__``.

Arrays (S = subnets, see shared/crd_layout.py): ``trunk.{k}.weight`` (S, in, out),
``trunk.{k}.bias`` (S, 1, out), ``force_head.*`` (out 3), ``contact_head.*`` (out 1),
``feat_mean`` / ``feat_std`` (S, N_FEATURES), ``force_scale`` ().

Metadata keys that loading checks: ``format``, ``format_version``, ``feature_layout_version``,
``net`` (``hidden``, ``sharing``). The rest (model_id, training config, data hash and split,
target scale, metrics, commands) is the model's provenance.

An ensemble (services/crd/model.py) is one file too: its metadata has ``ensemble`` (the
list of its members' metadata documents) instead of ``net``, and member k's arrays are stored
under ``m{k}/`` + the names above. Loading returns it as a :class:`Checkpoint` with no arrays of
its own and ``members`` set.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from shared.crd_layout import sharing_layout
from shared.features import FEATURE_LAYOUT_VERSION, N_FEATURES

FORMAT = "thrustwalk-crd"
FORMAT_VERSION = 1
META_KEY = "__meta__"


class CheckpointError(RuntimeError):
    """A checkpoint is missing, unreadable or incompatible; the message says what to do."""


@dataclass
class Checkpoint:
    """Arrays by name and the metadata document."""

    arrays: dict[str, npt.NDArray[np.float32]]
    meta: dict[str, Any] = field(default_factory=dict)
    members: tuple[Checkpoint, ...] = ()  # an ensemble's networks (then ``arrays`` is empty)

    @property
    def model_id(self) -> str:
        """A short name for logs and CrdPrediction.model_id."""
        return str(self.meta.get("model_id", "unnamed"))

    @property
    def hidden(self) -> tuple[int, ...]:
        """Hidden layer widths."""
        return tuple(int(h) for h in self.meta["net"]["hidden"])

    @property
    def sharing(self) -> Any:
        """The sharing mode string."""
        return self.meta["net"]["sharing"]


def weights_digest(arrays: dict[str, npt.NDArray[np.float32]]) -> str:
    """sha256 of the arrays (names, shapes, float32 bytes), hex: tells two models apart."""
    h = hashlib.sha256()
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name], dtype=np.float32)
        h.update(f"{name}:{a.shape}\n".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def save_checkpoint(path: Path, ckpt: Checkpoint) -> None:
    """Write ``ckpt`` to ``path`` (compressed npz); creates the parent directory."""
    meta = _with_format(ckpt.meta)
    arrays: dict[str, Any] = dict(ckpt.arrays)
    if ckpt.members:
        meta["ensemble"] = [_with_format(m.meta) for m in ckpt.members]
        for k, member in enumerate(ckpt.members):
            arrays.update({f"m{k}/{name}": a for name, a in member.arrays.items()})
    blob = np.frombuffer(json.dumps(meta, indent=1, sort_keys=True).encode(), dtype=np.uint8)
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays[META_KEY] = blob
    with path.open("wb") as f:
        np.savez_compressed(f, **arrays)


def _with_format(meta: dict[str, Any]) -> dict[str, Any]:
    out = dict(meta)
    out.setdefault("format", FORMAT)
    out.setdefault("format_version", FORMAT_VERSION)
    out.setdefault("feature_layout_version", FEATURE_LAYOUT_VERSION)
    return out


def _split_members(
    arrays: dict[str, npt.NDArray[np.float32]], meta: dict[str, Any], where: str
) -> Checkpoint:
    """An ensemble file's arrays and metadata as a Checkpoint with ``members``."""
    metas = meta["ensemble"]
    if not isinstance(metas, list) or not metas or not all(isinstance(m, dict) for m in metas):
        raise CheckpointError(f"{where}: 'ensemble' must be a non-empty list of member metadata")
    members = []
    for k, member_meta in enumerate(metas):
        prefix = f"m{k}/"
        mine = {n[len(prefix) :]: a for n, a in arrays.items() if n.startswith(prefix)}
        members.append(Checkpoint(mine, member_meta))
    stray = [n for n in arrays if not n.startswith(tuple(f"m{k}/" for k in range(len(metas))))]
    if stray:
        raise CheckpointError(f"{where}: arrays {sorted(stray)} belong to no ensemble member")
    return Checkpoint({}, {k: v for k, v in meta.items() if k != "ensemble"}, tuple(members))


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
    try:
        meta = json.loads(data.pop(META_KEY).tobytes().decode())
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise CheckpointError(f"{path}: corrupt metadata ({err})") from err
    if not isinstance(meta, dict):
        raise CheckpointError(f"{path}: metadata is not a JSON object")
    arrays = {k: v.astype(np.float32) for k, v in data.items()}
    ckpt = (
        _split_members(arrays, meta, str(path)) if "ensemble" in meta else Checkpoint(arrays, meta)
    )
    validate(ckpt, str(path))
    return ckpt


def validate(ckpt: Checkpoint, where: str = "checkpoint") -> None:
    """Check format, feature layout version and every array shape against the metadata (for
    an ensemble: its own format, then each member's)."""
    _check_format(ckpt.meta, where)
    if not ckpt.members:
        _validate_network(ckpt, where)
        return
    if ckpt.arrays:
        raise CheckpointError(f"{where}: an ensemble has no arrays of its own")
    for k, member in enumerate(ckpt.members):
        validate(member, f"{where} member {k}")


def _check_format(meta: dict[str, Any], where: str) -> None:
    if meta.get("format") != FORMAT or meta.get("format_version") != FORMAT_VERSION:
        raise CheckpointError(
            f"{where}: format {meta.get('format')!r} v{meta.get('format_version')}, "
            f"this code reads {FORMAT!r} v{FORMAT_VERSION}"
        )
    version = meta.get("feature_layout_version")
    if version != FEATURE_LAYOUT_VERSION:
        raise CheckpointError(
            f"{where}: trained with feature layout v{version}, this code builds "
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
    rng = np.random.default_rng(seed)
    s = sharing_layout(sharing).n_subnets  # type: ignore[arg-type]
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
    meta = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "feature_layout_version": FEATURE_LAYOUT_VERSION,
        "model_id": f"random-{sharing}-s{seed}",
        "net": {"hidden": list(hidden), "sharing": sharing},
    }
    return Checkpoint(arrays, meta)
