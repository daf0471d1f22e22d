"""Helpers every eval shares: what a run needs, whether a controller can run, the envelope."""

from __future__ import annotations

import hashlib
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import msgspec

from shared.config import CONFIGS_DIR, load_stack
from thrustwalk.episode import EpisodeSpec, missing_services
from thrustwalk.experiments.results import (
    ControllerResult,
    EvalResult,
    Metrics,
    combine_hashes,
    config_hash,
    versions,
)
from thrustwalk.experiments.runner import Backend, JobResult


@dataclass(frozen=True)
class RunOptions:
    """How to run an eval: backend, parallelism (local worker processes, or the workers of a
    Dask ``scheduler``), extra ``--set`` overrides, output directory."""

    backend: Backend = "stack"
    n_jobs: int = 2
    scheduler: str | None = None
    overrides: tuple[str, ...] = ()
    out_dir: Path = Path("artifacts/eval")
    configs_dir: Path = CONFIGS_DIR
    progress: bool = True
    command: tuple[str, ...] = field(default_factory=lambda: ("thrustwalk", *sys.argv[1:]))


def gait_period_s(scenario: str, overrides: tuple[str, ...], configs_dir: Path) -> float:
    """Period of the gait ``scenario`` walks [s] (1 / ``gait.gaits[<gait>].frequency_hz``)."""
    cfg = load_stack(list(overrides), configs_dir=configs_dir, scenario=scenario)
    return 1.0 / cfg.gait.gaits[cfg.scenario.gait].frequency_hz


def unavailable(spec: EpisodeSpec) -> str | None:
    """Why ``spec``'s controller cannot run in this checkout (None: it can)."""
    missing = missing_services(spec.controller)
    if missing:
        return f"controller {spec.controller!r} needs services {missing}, not built yet"
    if spec.controller != "crd":
        return None
    from shared.crd_checkpoint import resolve_checkpoint_path  # noqa: PLC0415

    cfg = spec.load()
    path = resolve_checkpoint_path(cfg.crd.checkpoint, Path(cfg.configs_dir))
    if not path.is_file():
        return (
            f"no CRD checkpoint at {path} (crd.checkpoint): make one with thrustwalk collect "
            "+ thrustwalk train"
        )
    return None


def file_sha16(path: Path) -> str:
    """The first 16 hex digits of ``path``'s SHA-256: how reports and caches name a checkpoint."""
    return hashlib.sha256(path.read_bytes()).hexdigest()[:16]


def model_info(spec: EpisodeSpec) -> dict[str, str] | None:
    """The CRD checkpoint a crd episode loads: path, model_id and file SHA-256 (None: not crd)."""
    if spec.controller != "crd":
        return None
    from shared.crd_checkpoint import load_checkpoint, resolve_checkpoint_path  # noqa: PLC0415

    cfg = spec.load()
    path = resolve_checkpoint_path(cfg.crd.checkpoint, Path(cfg.configs_dir))
    repo = Path(cfg.configs_dir).resolve().parent
    shown = str(path.relative_to(repo)) if path.is_relative_to(repo) else str(path)
    if not path.is_file():
        return {"path": shown, "model_id": "missing", "sha256": ""}
    return {"path": shown, "model_id": load_checkpoint(path).model_id, "sha256": file_sha16(path)}


def controller_result(
    metrics: Metrics | None,
    seeds: Sequence[int],
    results: Sequence[JobResult],
    rows: list[dict[str, object]],
) -> ControllerResult:
    """The envelope of one controller; ``error`` names every failed episode (if any)."""
    failed = [f"{r.key}: {r.error}" for r in results if r.error is not None]
    error = f"{len(failed)} of {len(results)} episodes failed: " + "; ".join(failed)
    return ControllerResult(
        metrics=metrics,
        seeds=sorted(set(seeds)),
        config_hash=combine_hashes(r.config_hash for r in results),
        episodes=rows,
        error=error if failed else None,
    )


def skipped(reason: str, seeds: Sequence[int], specs: Sequence[EpisodeSpec]) -> ControllerResult:
    """A controller that could not run at all."""
    return ControllerResult(
        metrics=None,
        seeds=sorted(set(seeds)),
        config_hash=combine_hashes(config_hash(s.load()) for s in specs),
        error=reason,
    )


def envelope(
    name: str,
    title: str,
    *,
    opts: RunOptions,
    protocol: msgspec.Struct,
    controllers: dict[str, ControllerResult],
    wall_s: float,
) -> EvalResult:
    """The EvalResult of one eval (checks and plots are added by the eval)."""
    return EvalResult(
        eval=name,
        title=title,
        command=list(opts.command),
        backend=opts.backend,
        wall_s=round(wall_s, 1),
        protocol={**msgspec.to_builtins(protocol), "overrides": list(opts.overrides)},
        controllers=controllers,
        versions=versions(),
    )


def write_result(result: EvalResult, out_dir: Path) -> Path:
    """``out_dir/<eval>.json``."""
    from thrustwalk.experiments.results import encode  # noqa: PLC0415

    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / f"{result.eval}.json"
    path.write_bytes(encode(result) + b"\n")
    return path
