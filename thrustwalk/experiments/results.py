"""The one JSON shape of every ``thrustwalk eval`` (push, sweep, cat, trot, transfer).

```
{"eval": "push", "title": ..., "command": [...], "backend": "stack", "wall_s": ...,
 "protocol": {...the experiment config as run...},
 "controllers": {"<name>": {"metrics": {...}, "seeds": [0], "config_hash": "3f2a...",
                            "episodes": [{...one row per episode...}], "error": null}},
 "checks": {"<claim>": true}, "plots": ["push_roll.png"], "versions": {...}, "notes": [...]}
```

``metrics`` is eval-specific (the names the issue asks for). ``config_hash`` is the SHA-256
(first 16 hex digits) of the resolved stack config of an episode, without the machine-specific
``configs_dir``, so the same protocol gives the same hash on any checkout; a controller with
several episodes gets the hash of its episodes' hashes in order (:func:`combine_hashes`). A controller that could not run has ``error`` set and no episodes: failures
are reported, not dropped.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import platform
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import msgspec

from shared.config.stack import StackConfig
from thrustwalk.provenance import code_version

JSON = Any  # a value msgspec can encode (an episode row: run_episode's metrics + verdict)

_PACKAGES = ("numpy", "pybullet", "pin", "osqp", "torch", "msgspec", "eclipse-zenoh", "matplotlib")


class _Metrics(msgspec.Struct, kw_only=True, tag_field="kind"):
    """Base of the per-eval metrics (tagged, so a document decodes back to its type)."""


class PushMetrics(_Metrics, tag="push"):
    """E2 for one controller: over its seeds (one by default)."""

    fell: bool  # any episode fell
    recovered: bool  # every episode recovered
    recovery_time_s: float | None  # mean over the recovered episodes, from the push onset
    max_roll_deg: float  # largest |roll| after the onset, over the episodes
    fall_time_s: float | None  # the earliest fall
    n_episodes: int
    n_recovered: int
    pre_push_max_roll_deg: float  # undisturbed gait before the push (should be inside the band)


class SweepMetrics(_Metrics, tag="sweep"):
    """The sweep for one controller: success rate overall and per force / direction."""

    success_rate: float
    n_episodes: int
    n_recovered: int
    n_fell: int
    n_errors: int
    by_force: dict[str, float]  # "15" -> success rate at 15 N (all directions and seeds)
    by_direction: dict[str, float]
    by_force_direction: dict[str, dict[str, float]]
    mean_recovery_time_s: float | None


class GaitMetrics(_Metrics, tag="gait"):
    """E3/E4 (and E5's closed loop) for one controller: means over its seeds."""

    roll_rmse_deg: float
    pitch_rmse_deg: float
    max_abs_roll_deg: float
    mean_thrust_n: float
    forward_distance_m: float
    sim_time_s: float
    fell: bool
    fall_time_s: float | None


class TransferMetrics(_Metrics, tag="transfer"):
    """E5 for one controller/model on the stand-in domain: closed loop and offline ω̇ RMSE."""

    closed_loop: GaitMetrics | None
    offline_rmse_rad_s2: list[float] | None = None  # roll, pitch, yaw; None: no model
    offline_nominal_rmse_rad_s2: list[float] | None = None
    offline_reduction_pct: list[float] | None = None
    contact_accuracy: float | None = None


Metrics = PushMetrics | SweepMetrics | GaitMetrics | TransferMetrics


class ControllerResult(msgspec.Struct, kw_only=True):
    """One controller (or model) of one eval."""

    metrics: Metrics | None
    seeds: list[int]
    config_hash: str
    episodes: list[dict[str, JSON]] = msgspec.field(default_factory=list)
    error: str | None = None
    model: dict[str, str] | None = None  # the CRD checkpoint run: path, model_id, sha256


class EvalResult(msgspec.Struct, kw_only=True):
    """What every eval prints with ``--json`` and writes to ``OUT/<eval>.json``."""

    eval: str
    title: str
    command: list[str]
    backend: str
    wall_s: float
    protocol: dict[str, JSON]
    controllers: dict[str, ControllerResult]
    checks: dict[str, bool] = msgspec.field(default_factory=dict)
    plots: list[str] = msgspec.field(default_factory=list)
    versions: dict[str, str] = msgspec.field(default_factory=dict)
    notes: list[str] = msgspec.field(default_factory=list)

    def ok(self) -> bool:
        """Every controller ran (the checks are findings, not errors)."""
        return all(c.error is None for c in self.controllers.values())


def config_hash(cfg: StackConfig) -> str:
    """Hash of one resolved config (see the module docstring); stable across checkouts."""
    return builtins_hash(msgspec.to_builtins(cfg))


def builtins_hash(doc: dict[str, Any]) -> str:
    """:func:`config_hash` of a config already turned into builtins (and perhaps pruned)."""
    kept = {k: v for k, v in doc.items() if k != "configs_dir"}
    return hashlib.sha256(msgspec.json.encode(kept, order="sorted")).hexdigest()[:16]


def combine_hashes(hashes: Iterable[str]) -> str:
    """One hash for several episodes (order matters); a single episode keeps its own."""
    items = list(hashes)
    if len(items) == 1:
        return items[0]
    return hashlib.sha256("\n".join(items).encode()).hexdigest()[:16]


#: CPU features that select different numpy / OpenBLAS / Bullet kernels (and so roundings).
_SIMD_FLAGS = ("sse4_2", "avx", "avx2", "fma", "avx512f")


def cpu_description(cpuinfo: Path = Path("/proc/cpuinfo")) -> str:
    """The CPU model and its SIMD level, e.g. ``"AMD EPYC; avx avx2 fma"``.

    Why: identical package versions on two CPUs with different SIMD kernels give results that
    differ in rounding, and the sweep's trials at the edge of recovery amplify that (measured:
    the same commit moved E2's numbers between two machines), so a result names its CPU.
    """
    try:
        text = cpuinfo.read_text()
    except OSError:
        return platform.processor() or "unknown"
    fields = dict(
        (k.strip(), v.strip()) for k, _, v in (line.partition(":") for line in text.splitlines())
    )
    flags = set(fields.get("flags", "").split())
    simd = " ".join(f for f in _SIMD_FLAGS if f in flags)
    return f"{fields.get('model name', 'unknown')}; {simd or 'no simd flags'}"


def versions() -> dict[str, str]:
    """Python, platform, CPU and the versions of the packages the numbers depend on."""
    import os  # noqa: PLC0415

    out = {
        "python": platform.python_version(),
        "platform": platform.platform(),
        "cpus": str(os.cpu_count()),
        "cpu": cpu_description(),
    }
    for name in _PACKAGES:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = "not installed"
    out["thrustwalk_commit"] = code_version()
    return out


def encode(result: EvalResult) -> bytes:
    """The JSON document (indented keys in struct order)."""
    return msgspec.json.format(msgspec.json.encode(result), indent=1)


def decode(data: bytes | str) -> EvalResult:
    """Parse and validate a document written by :func:`encode`."""
    return msgspec.json.decode(data, type=EvalResult)
