"""E5 transfer: the shipped CRD model on a "hardware stand-in" sim, before and after fine-tuning.

The procedure (configs/experiments/transfer.yaml), each step the project's own command:

1. ``thrustwalk collect`` on the stand-in domain (configs/experiments/hardware_standin.yaml):
   a training collection and a separate held-out one (other seed, never trained on);
2. strip the contact labels of the training collection (``strip.strip_directory``): the
   hardware has no contact sensors;
3. ``thrustwalk train --init <shipped> --freeze-contact`` on the stripped data (L_GRF only);
4. ``thrustwalk eval offline`` of both models on the held-out stand-in episodes (ω̇ RMSE);
5. closed loop on the stand-in: the cat gait with legs only, nominal MPC, CRD MPC with the
   shipped model and with the fine-tuned one.

The learning never sees the stand-in's parameters: training and the offline evaluation use
the nominal robot model, as they would on the real robot.

Outputs are reused when present (a rerun resumes): the collections always, the fine-tuned model
and the offline results only for the same base model and fine-tuning overrides (their names
carry the model's sha256 prefix and, with ``train_overrides``, a hash of those), so a new
shipped model or a new fine-tuning recipe is fine-tuned and evaluated afresh.
"""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import msgspec

from thrustwalk.experiments.common import RunOptions, file_sha16
from thrustwalk.experiments.gaits import Variant, run_gait
from thrustwalk.experiments.protocol import TransferProtocol, domain_overrides
from thrustwalk.experiments.results import EvalResult, GaitMetrics, TransferMetrics
from thrustwalk.experiments.strip import strip_directory
from thrustwalk.provenance import cwd_relative

AXES = ("roll", "pitch", "yaw")


@dataclass
class Steps:
    """The commands run (or reused because their output existed), in order, for the report."""

    commands: list[str] = field(default_factory=list)

    def cli(
        self,
        args: list[str],
        *,
        output: Path | None = None,
        capture: bool = False,
        attempts: int = 1,
    ) -> str:
        """Run ``thrustwalk ARGS`` (skipped when ``output`` exists); stdout if ``capture``.

        ``attempts`` > 1 re-runs a failed command (``collect`` resumes: only the episodes that
        failed run again); every attempt is listed.
        """
        text = "thrustwalk " + " ".join(_quote(a) for a in args)
        if output is not None and output.exists():
            self.commands.append(f"{text}   # reused: {output} exists")
            return ""
        for attempt in range(1, attempts + 1):
            self.commands.append(text if attempt == 1 else f"{text}   # attempt {attempt}")
            print(f"eval transfer: {text}", file=sys.stderr)
            proc = subprocess.run(
                [sys.executable, "-m", "thrustwalk.cli.main", *args],
                stdout=subprocess.PIPE if capture else None,
                text=True,
                check=False,
            )
            if proc.returncode == 0:
                return proc.stdout or ""
        raise RuntimeError(f"`{text}` exited with code {proc.returncode}, {attempts} attempts")


def _quote(arg: str) -> str:
    return f"'{arg}'" if any(c in arg for c in " []{},") else arg


def _sets(overrides: tuple[str, ...]) -> list[str]:
    return [x for o in overrides for x in ("--set", o)]


def _offline(steps: Steps, model: Path, data: Path, out: Path) -> dict[str, Any]:
    """``thrustwalk eval offline`` of ``model`` on ``data``; its JSON (reused from ``out``)."""
    saved = out / "e1_offline.json"
    if not saved.is_file():
        args = ["eval", "offline", "--model", str(model), "--data", str(data)]
        steps.cli([*args, "--out", str(out), "--json", "--log-level", "WARNING"], capture=True)
    else:
        steps.commands.append(f"thrustwalk eval offline --model {model} --data {data}  # reused")
    doc: dict[str, Any] = json.loads(saved.read_text())
    return doc


def _overrides_suffix(overrides: tuple[str, ...]) -> str:
    """'' without fine-tuning overrides (the names of earlier runs), else '_' + 8 hex digits."""
    if not overrides:
        return ""
    return "_" + hashlib.sha256("\n".join(overrides).encode()).hexdigest()[:8]


def _checkpoint_override(path: Path) -> str:
    """``crd.checkpoint=`` naming ``path`` relative to the working directory where possible.

    The path enters config_hash, which must not depend on where the checkout lies.
    """
    return f"crd.checkpoint={cwd_relative(path.resolve())}"


def run_transfer(
    protocol: TransferProtocol, opts: RunOptions, work: Path, base_model: Path
) -> EvalResult:
    """Run the E5 procedure in ``work`` (collections, stripped copy, fine-tuned model)."""
    t0 = time.monotonic()
    steps = Steps()
    dom = domain_overrides(protocol.domain)
    train_dir, held_dir = work / "standin_train", work / "standin_heldout"
    tag = file_sha16(base_model)
    tuned_tag = tag + _overrides_suffix(protocol.train_overrides)
    nolabel_dir, tuned = work / "standin_train_nolabels", work / f"crd_standin_{tuned_tag}.npz"
    jobs = ["--jobs", str(opts.n_jobs)]
    if opts.scheduler is not None:
        jobs += ["--scheduler", opts.scheduler]
    for d, n, seed in (
        (train_dir, protocol.train_episodes, protocol.train_seed),
        (held_dir, protocol.heldout_episodes, protocol.heldout_seed),
    ):
        args = ["collect", "--episodes", str(n), "--out", str(d), "--seed", str(seed), *jobs]
        steps.cli([*args, *_sets(dom), *_sets(opts.overrides)], attempts=3)
    stripped = strip_directory(train_dir, nolabel_dir)
    steps.commands.append(
        f"# strip contact labels: {train_dir} -> {nolabel_dir} "
        f"({stripped.episodes} episodes, {stripped.states} states)"
    )
    train = ["train", "--data", str(nolabel_dir), "--out", str(tuned), "--init", str(base_model)]
    steps.cli([*train, "--freeze-contact", *_sets(protocol.train_overrides)], output=tuned)
    before = _offline(steps, base_model, held_dir, work / f"offline_before_{tag}")
    after = _offline(steps, tuned, held_dir, work / f"offline_after_{tuned_tag}")
    variants = [
        Variant("none", "none", dom),
        Variant("nominal", "nominal", dom),
        Variant("crd_before", "crd", (*dom, _checkpoint_override(base_model))),
        Variant("crd_after", "crd", (*dom, _checkpoint_override(tuned))),
    ]
    title = "E5 transfer: hardware stand-in domain, CRD before/after frozen-contact fine-tuning"
    result, traces, falls = run_gait("transfer", title, protocol.closed_loop, variants, opts)
    offline = {"nominal": before, "crd_before": before, "crd_after": after}
    for name, ctrl in result.controllers.items():
        gm = ctrl.metrics if isinstance(ctrl.metrics, GaitMetrics) else None
        doc = offline.get(name)
        m = TransferMetrics(closed_loop=gm)
        if doc is not None and name == "nominal":
            m.offline_rmse_rad_s2 = doc["rmse_nominal_rad_s2"]
        elif doc is not None:
            m.offline_rmse_rad_s2 = doc["rmse_crd_rad_s2"]
            m.offline_nominal_rmse_rad_s2 = doc["rmse_nominal_rad_s2"]
            m.offline_reduction_pct = doc["reduction_pct"]
            m.contact_accuracy = doc.get("contact_accuracy")
        ctrl.metrics = m
    _checks(result, before, after)
    result.protocol = {
        **msgspec.to_builtins(protocol),
        "overrides": list(opts.overrides),
        "domain_overrides": list(dom),
        "base_model": str(base_model),
        "commands": steps.commands,
    }
    result.notes.append(f"fine-tuned model: {tuned} (data {nolabel_dir}, no contact labels)")
    result.wall_s = round(time.monotonic() - t0, 1)
    if traces:
        from thrustwalk.experiments.plots import plot_roll  # noqa: PLC0415

        path = opts.out_dir / "transfer_cat_roll.png"
        plot_roll(path, traces, title=title, fall_times_s=falls)
        result.plots.append(path.name)
    return result


def _checks(result: EvalResult, before: dict[str, Any], after: dict[str, Any]) -> None:
    b, a = before["rmse_crd_rad_s2"], after["rmse_crd_rad_s2"]
    result.checks["offline_after_below_before_all_axes"] = all(
        x < y for x, y in zip(a, b, strict=True)
    )
    cb = result.controllers.get("crd_before")
    ca = result.controllers.get("crd_after")
    mb = cb.metrics if cb is not None else None
    ma = ca.metrics if ca is not None else None
    if isinstance(mb, TransferMetrics) and isinstance(ma, TransferMetrics):
        lb, la = mb.closed_loop, ma.closed_loop
        if lb is not None and la is not None:
            result.checks["cat_roll_rmse_after_below_before"] = la.roll_rmse_deg < lb.roll_rmse_deg
