"""``thrustwalk collect --episodes N --out DIR [--seed S] [--jobs J]``: CRD training data.

Runs N lockstep episodes of the real stack (``thrustwalk.episode.run_episode``: router, sim, gait,
mpc and recorder as processes on a private router, each stack under its own robot name
``collect_<i>``), with the paper's randomisation planned by
``thrustwalk.learn.collect_plan.plan_episode(crd.collect, seed, i)``. Each episode is recorded to
``DIR/episode_<i>.mcap`` with a ``DIR/episode_<i>.json`` sidecar (plan, overrides, metrics,
``thrustwalk.provenance.code_version``); ``DIR/manifest.json`` records the command. Up to J
episodes run at once, each in its own worker process, or, with ``--scheduler`` (or
``$THRUSTWALK_SCHEDULER``), one per task on the workers of a Dask cluster (thrustwalk/cluster.py).
Either way an episode records into its worker's own temporary directory and returns the
recording's bytes with its sidecar; this process writes both into DIR, each atomically (a
temporary name, then a rename; the recording before its sidecar), so workers need no shared
disk, and an episode rerun after its worker died leaves neither a half file nor a second copy.
Episodes whose sidecar already matches
the plan and the settings a collection can depend on (``collection_hash``: the resolved stack
config without the CRD's own settings, :func:`collection_hash`) are skipped (resume); the same
seed gives the same plans, and the lockstep stack the same states. An episode recorded under
another config (other MPC weights, say) runs again: a directory is never a mix of two
controllers' data. The sidecar also keeps the whole config's ``stack_hash`` (provenance);
sidecars written before ``collection_hash`` existed are matched on it.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import msgspec
from tqdm import tqdm

from shared.args import add_config_args, load_from_args
from shared.config import ConfigError
from shared.config.stack import StackConfig
from shared.mcap_read import is_complete
from thrustwalk.cluster import (
    ClusterError,
    add_scheduler_argument,
    as_done,
    episode_workers,
    scheduler_address,
)
from thrustwalk.episode import EpisodeError, EpisodeSpec, run_episode
from thrustwalk.experiments.results import builtins_hash, config_hash
from thrustwalk.learn.collect_plan import plan_episode
from thrustwalk.provenance import code_version


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Episodes, output directory, seed, parallel jobs, and the config arguments."""
    parser.add_argument("--episodes", type=int, required=True, help="number of episodes")
    parser.add_argument("--out", type=Path, required=True, help="output directory")
    parser.add_argument("--seed", type=int, default=0, help="collection seed (plans all episodes)")
    parser.add_argument("--jobs", type=int, default=1, help="episodes run at the same time")
    add_scheduler_argument(parser)
    parser.add_argument("--first", type=int, default=0, help="index of the first episode")
    parser.add_argument("--force", action="store_true", help="re-run episodes already present")
    parser.add_argument(
        "--retries", type=int, default=2, help="re-runs of an episode that failed to run"
    )
    add_config_args(parser)


@dataclass(frozen=True)
class Recorded:
    """One collected episode as its worker returns it: the sidecar and the recording's bytes."""

    sidecar: dict[str, Any]
    mcap: bytes


def run_one(plan: dict[str, Any], settings: dict[str, Any]) -> Recorded:
    """Run one planned episode (on a worker), recorded in the worker's own temporary directory;
    return the sidecar document and the recording's bytes (nothing stays on the worker)."""
    overrides = [*settings["plan_overrides"], *settings["extra"]]
    with tempfile.TemporaryDirectory(prefix="tw_collect_") as tmp:
        record = Path(tmp) / f"{plan['name']}.mcap"
        spec = EpisodeSpec(
            scenario=plan["gait"],
            controller=settings["controller"],
            seed=plan["sim_seed"],
            duration_s=plan["duration_s"],
            overrides=tuple(overrides),
            record=record,
            configs_dir=Path(settings["configs_dir"]),
        )
        for attempt in range(settings["retries"] + 1):
            try:
                result = run_episode(spec)
                break
            except EpisodeError:  # e.g. a service slow to start on a loaded machine
                if attempt == settings["retries"]:
                    raise
        data = record.read_bytes()
    sidecar = {
        "gait": plan["gait"],
        "seed": plan["sim_seed"],
        "plan": plan,
        "controller": settings["controller"],
        "overrides": overrides,
        "excitation": settings["excitation"],
        "code_version": settings["code_version"],
        "stack_hash": settings["stack_hash"],
        "collection_hash": settings["collection_hash"],
        "metrics": result.metrics,
    }
    return Recorded(sidecar, data)


def write_atomic(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` so that ``path`` is either absent or whole: a temporary file
    beside it, flushed to disk, then renamed over it (a rename within a directory is atomic)."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".part")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def save_episode(out: Path, name: str, episode: Recorded) -> None:
    """``out/<name>.mcap``, then ``out/<name>.json``: a sidecar names a finished recording."""
    write_atomic(out / f"{name}.mcap", episode.mcap)
    write_atomic(out / f"{name}.json", json.dumps(episode.sidecar, indent=1).encode())


def collection_hash(cfg: StackConfig) -> str:
    """Hash of the settings a collection run can depend on: the resolved stack config less the
    CRD's own settings (all of ``crd`` but ``crd.collect``, and ``mpc.crd``).

    Why: collect runs the nominal MPC or none (``crd.collect.controller``), never the crd
    service or the MPC's crd mode, so those settings cannot change what is recorded; hashing
    them made a CRD-side change (the crd mode's R, say) re-run every collection that
    ``eval transfer`` reuses, for identical data.
    """
    doc = msgspec.to_builtins(cfg)
    doc["crd"] = {"collect": doc["crd"]["collect"]}
    doc["mpc"].pop("crd")
    return builtins_hash(doc)


def episode_done(
    out: Path, plan: dict[str, Any], collection: str, *, stack_hash: str | None = None
) -> bool:
    """Whether ``out`` holds a finished recording of ``plan`` made under ``collection``
    (a :func:`collection_hash`); a sidecar from before that hash existed matches on the
    whole config's ``stack_hash`` instead.

    Sidecars with neither hash count as not done: what they ran is unknown.
    """
    sidecar = out / f"{plan['name']}.json"
    if not sidecar.is_file() or not is_complete(out / f"{plan['name']}.mcap"):
        return False
    try:
        doc = json.loads(sidecar.read_text())
    except json.JSONDecodeError:
        return False
    if doc.get("plan") != plan:
        return False
    if "collection_hash" in doc:
        return bool(doc["collection_hash"] == collection)
    return stack_hash is not None and doc.get("stack_hash") == stack_hash


def run(args: argparse.Namespace) -> int:
    """Plan, run in parallel with a progress bar, write sidecars and the manifest."""
    try:
        cfg = load_from_args(args)
    except ConfigError as err:
        print(f"collect: {err}", file=sys.stderr)
        return 1
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    col = cfg.crd.collect
    code = code_version()
    if code.endswith("+dirty"):
        print(
            f"collect: warning: this checkout ({code}) has uncommitted changes, and every episode "
            "starts its services from it: do not edit it until collect ends (or collect from a "
            "`git worktree` snapshot)",
            file=sys.stderr,
        )
    stack_hash, collection = config_hash(cfg), collection_hash(cfg)
    plans = [plan_episode(col, args.seed, i) for i in range(args.first, args.first + args.episodes)]
    jobs: list[tuple[dict[str, Any], dict[str, Any]]] = []
    for p in plans:
        doc = json.loads(json.dumps(p.to_json()))  # tuples -> lists, as read back
        if args.force or not episode_done(out, doc, collection, stack_hash=stack_hash):
            settings = {
                "plan_overrides": p.overrides(),
                "extra": [*col.extra_overrides, *args.overrides],
                "controller": col.controller,
                "configs_dir": str(Path(args.configs).resolve()),  # workers' cwd differs
                "excitation": col.excitation_std_n > 0,
                "retries": max(args.retries, 0),
                "code_version": code,
                "stack_hash": stack_hash,
                "collection_hash": collection,
            }
            jobs.append((doc, settings))
    manifest = {
        "command": ["thrustwalk", *sys.argv[1:]],
        "seed": args.seed,
        "episodes": args.episodes,
        "first": args.first,
        "code_version": code,
        "stack_hash": stack_hash,
        "collection_hash": collection,
        "collect_config": msgspec.to_builtins(col),
    }
    (out / "manifest.json").write_text(json.dumps(manifest, indent=1))
    failed: list[str] = []
    bar = tqdm(total=len(plans), initial=len(plans) - len(jobs), desc="collect", unit="ep")
    # `eval offline` runs this with its own arguments, which may lack --scheduler.
    scheduler = scheduler_address(getattr(args, "scheduler", None))
    calls = {doc["name"]: (doc, s) for doc, s in jobs}
    try:
        with (
            episode_workers(args.jobs, scheduler, Path(args.configs)) as workers,
            as_done(workers.executor, run_one, calls) as done,
        ):
            for name, fut in done:
                try:
                    save_episode(out, name, fut.result())
                except Exception as err:
                    failed.append(name)
                    tqdm.write(f"collect: {name} failed: {err}", file=sys.stderr)
                bar.update(1)
    except ClusterError as err:
        print(f"collect: {err}", file=sys.stderr)
        return 1
    finally:
        bar.close()
    print(f"collect: {len(plans) - len(failed)}/{len(plans)} episodes in {out}")
    return 1 if failed else 0
