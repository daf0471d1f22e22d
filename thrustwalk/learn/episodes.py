"""A directory of recorded episodes -> per-episode samples, content hashes, and the split.

A data directory holds ``<name>.mcap`` recordings (``thrustwalk collect`` writes them, with a
``<name>.json`` sidecar naming the episode's seed, gait and randomisation). Samples of each
episode are cached in ``DIR/.cache`` (keyed by file size, mtime, the feature layout version and
the data config), so rebuilding a dataset after the first time takes a second.

The split is BY EPISODE (samples of one episode are strongly correlated, so a split by sample
would leak), stratified by gait, seeded, and recorded in the checkpoint with every episode's
content hash: ``eval offline`` can then prove its episodes were never trained on.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import msgspec
import numpy as np

from shared.config.crd import CrdDataConfig
from shared.config.robot import RobotParams
from shared.features import FEATURE_LAYOUT_VERSION
from shared.robot import RobotModel
from thrustwalk.learn.dataset import Samples, build_samples, load_states

CACHE_DIR = ".cache"
_CACHE_VERSION = 1


@dataclass
class Episode:
    """One recording: its name, content hash, sidecar metadata and aligned samples."""

    name: str
    sha256: str
    meta: dict[str, Any]
    samples: Samples = field(repr=False)

    @property
    def gait(self) -> str:
        """The gait the sidecar names (``unknown`` without one)."""
        return str(self.meta.get("gait", "unknown"))

    @property
    def has_labels(self) -> bool:
        """Whether the episode has ground-truth contact labels."""
        return self.samples.contact is not None


@dataclass(frozen=True)
class Split:
    """Episode names per role."""

    train: tuple[str, ...]
    val: tuple[str, ...]
    test: tuple[str, ...]


def discover(data_dir: Path) -> list[Path]:
    """The recordings of ``data_dir``, sorted by name.

    In a ``thrustwalk collect`` directory (it has a ``manifest.json``) only the episodes with
    a sidecar are complete; a recording still being written, or of a failed run, is skipped.
    """
    if not data_dir.is_dir():
        raise FileNotFoundError(f"data directory {data_dir} does not exist")
    paths = sorted(data_dir.glob("*.mcap"))
    if (data_dir / "manifest.json").is_file():
        paths = [p for p in paths if p.with_suffix(".json").is_file()]
    return paths


def _cache_key(path: Path, cfg: CrdDataConfig, dt: float, window: int) -> str:
    st = path.stat()
    text = f"{_CACHE_VERSION}|{FEATURE_LAYOUT_VERSION}|{st.st_size}|{st.st_mtime_ns}|{dt}|{window}|"
    text += msgspec.json.encode(cfg).decode()
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def load_episode(
    path: Path,
    model: RobotModel,
    params: RobotParams,
    cfg: CrdDataConfig,
    control_dt_s: float,
    *,
    window_ticks: int = 1,
    use_cache: bool = True,
) -> Episode:
    """Samples of one recording (from the cache when it is current), ground truth averaged
    over ``window_ticks`` (thrustwalk/learn/dataset.py)."""
    sidecar = path.with_suffix(".json")
    meta: dict[str, Any] = json.loads(sidecar.read_text()) if sidecar.is_file() else {}
    key = _cache_key(path, cfg, control_dt_s, window_ticks)
    cache = path.parent / CACHE_DIR / f"{path.stem}.w{window_ticks}.{key}.npz"
    if use_cache and cache.is_file():
        with np.load(cache, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
        sha = str(arrays.pop("__sha256__"))
        values = {f.name: arrays.get(f.name) for f in fields(Samples)}
        return Episode(path.stem, sha, meta, Samples(**values))  # type: ignore[arg-type]
    states, sha = load_states(path)
    samples = build_samples(states, model, params, cfg, control_dt_s, window_ticks=window_ticks)
    if use_cache:
        arrays = {f.name: getattr(samples, f.name) for f in fields(Samples)}
        present = {k: v for k, v in arrays.items() if v is not None}
        write_cache(cache, path.stem, window_ticks, sha, present)
    return Episode(path.stem, sha, meta, samples)


def write_cache(
    cache: Path, stem: str, window_ticks: int, sha: str, arrays: dict[str, Any]
) -> None:
    """Write ``cache`` whole or not at all, and drop the episode's stale caches.

    Two trainings on one data directory (models/README.md runs two at a time) build the same
    caches at the same time: a reader must never see a half-written file, and a writer must
    not delete the current file another one has just finished. So the file is written under a
    per-process name the stale-cache glob does not match and renamed into place (atomic).
    """
    cache.parent.mkdir(exist_ok=True)
    for old in cache.parent.glob(f"{stem}.w{window_ticks}.*.npz"):
        if old.name != cache.name:
            old.unlink(missing_ok=True)
    tmp = cache.with_name(f"{cache.name}.{os.getpid()}.tmp")
    try:
        with tmp.open("wb") as fh:
            np.savez(fh, __sha256__=np.asarray(sha), **arrays)
        os.replace(tmp, cache)
    except BaseException:  # a full disk or ^C: no orphan (a killed process still leaves one)
        tmp.unlink(missing_ok=True)
        raise


def load_episodes(
    data_dir: Path,
    model: RobotModel,
    params: RobotParams,
    cfg: CrdDataConfig,
    control_dt_s: float,
    *,
    window_ticks: int = 1,
    progress: Callable[[str], None] | None = None,
) -> list[Episode]:
    """Every recording of ``data_dir`` (episodes with no usable sample are skipped)."""
    out = []
    for path in discover(data_dir):
        if progress is not None:
            progress(path.stem)
        ep = load_episode(path, model, params, cfg, control_dt_s, window_ticks=window_ticks)
        if len(ep.samples):
            out.append(ep)
    if not out:
        raise FileNotFoundError(f"{data_dir}: no recordings with usable samples (*.mcap)")
    return out


def split_episodes(
    episodes: Sequence[Episode], fractions: tuple[float, float, float], seed: int
) -> Split:
    """Seeded split by episode, stratified by gait; val and test get >= 1 episode each."""
    if len(episodes) < 3:
        raise ValueError(
            f"need at least 3 episodes to split into train/val/test, got {len(episodes)}"
        )
    total = sum(fractions)
    f_val, f_test = fractions[1] / total, fractions[2] / total
    rng = np.random.default_rng(seed)
    roles: dict[str, list[str]] = {"train": [], "val": [], "test": []}
    by_gait: dict[str, list[str]] = {}
    for ep in sorted(episodes, key=lambda e: e.name):
        by_gait.setdefault(ep.gait, []).append(ep.name)
    for gait in sorted(by_gait):
        names = [by_gait[gait][i] for i in rng.permutation(len(by_gait[gait]))]
        n_test = round(f_test * len(names))
        n_val = round(f_val * len(names))
        roles["test"] += names[:n_test]
        roles["val"] += names[n_test : n_test + n_val]
        roles["train"] += names[n_test + n_val :]
    for role in ("test", "val"):  # small sets: make sure both held-out roles exist
        if not roles[role] and len(roles["train"]) > 1:
            roles[role].append(roles["train"].pop())
    return Split(*(tuple(sorted(roles[r])) for r in ("train", "val", "test")))


def data_hash(episodes: Sequence[Episode]) -> str:
    """sha256 over the sorted (name, content hash) of ``episodes``."""
    h = hashlib.sha256()
    for ep in sorted(episodes, key=lambda e: e.name):
        h.update(f"{ep.name}:{ep.sha256}\n".encode())
    return h.hexdigest()


def select(episodes: Sequence[Episode], names: Sequence[str]) -> Samples:
    """The samples of the named episodes, stacked."""
    wanted = set(names)
    return Samples.concat([ep.samples for ep in episodes if ep.name in wanted])
