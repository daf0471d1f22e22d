"""E3 (cat gait) and E4 (normal trot): closed-loop roll RMSE and mean thrust per controller.

Also the closed loop of E5, where the "controllers" are a controller plus a model
(``crd_before`` / ``crd_after`` are crd with ``crd.checkpoint`` set).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from statistics import mean

from thrustwalk.episode import EpisodeSpec
from thrustwalk.experiments.common import (
    RunOptions,
    controller_result,
    envelope,
    gait_period_s,
    model_info,
    skipped,
    unavailable,
)
from thrustwalk.experiments.protocol import Controller, GaitProtocol
from thrustwalk.experiments.results import ControllerResult, EvalResult, GaitMetrics
from thrustwalk.experiments.runner import Job, JobResult, run_jobs
from thrustwalk.metrics import Trace


@dataclass(frozen=True)
class Variant:
    """One column of a gait eval: a name, the controller, and its own overrides."""

    name: str
    controller: Controller
    overrides: tuple[str, ...] = ()


def gait_metrics(results: Sequence[JobResult]) -> GaitMetrics | None:
    """Means over the seeds (``fell``: any seed fell; the earliest fall)."""
    ms = [r.metrics for r in results if r.error is None]
    if not ms:
        return None
    falls = [m["fall_time_s"] for m in ms if m["fall_time_s"] is not None]

    def avg(key: str) -> float:
        return round(mean(float(m[key]) for m in ms), 4)

    return GaitMetrics(
        roll_rmse_deg=avg("roll_rmse_deg"),
        pitch_rmse_deg=avg("pitch_rmse_deg"),
        max_abs_roll_deg=round(max(float(m["max_abs_roll_deg"]) for m in ms), 3),
        mean_thrust_n=avg("mean_thrust_n"),
        forward_distance_m=avg("forward_distance_m"),
        sim_time_s=avg("sim_time_s"),
        fell=bool(falls),
        fall_time_s=min(falls) if falls else None,
    )


def _row(seed: int, r: JobResult) -> dict[str, object]:
    keys = (
        "roll_rmse_deg",
        "pitch_rmse_deg",
        "max_abs_roll_deg",
        "mean_thrust_n",
        "forward_distance_m",
        "fell",
        "fall_time_s",
        "sim_time_s",
        "total_wall_s",
        "rtf",
    )
    return {"seed": seed, **{k: r.metrics.get(k) for k in keys}, "error": r.error}


def run_gait(
    name: str,
    title: str,
    protocol: GaitProtocol,
    variants: Sequence[Variant],
    opts: RunOptions,
) -> tuple[EvalResult, dict[str, Trace], dict[str, float | None]]:
    """Every variant x seed of ``protocol``; the result, seed 0's traces, and fall times."""
    t0 = time.monotonic()
    extra = opts.overrides
    specs = {
        v.name: [
            EpisodeSpec(
                scenario=protocol.scenario,
                controller=v.controller,
                seed=s,
                duration_s=protocol.duration_s,
                overrides=(*v.overrides, *extra),
                configs_dir=opts.configs_dir,
            )
            for s in protocol.seeds
        ]
        for v in variants
    }
    reasons = {n: unavailable(ss[0]) for n, ss in specs.items()}
    jobs = [
        Job(f"{n}/s{sp.seed}", sp, keep_trace=True)
        for n, ss in specs.items()
        if reasons[n] is None
        for sp in ss
    ]
    results = {
        j.key: r
        for j, r in zip(
            jobs,
            run_jobs(
                jobs,
                backend=opts.backend,
                n_jobs=opts.n_jobs,
                scheduler=opts.scheduler,
                desc=f"eval {name}",
                progress=opts.progress,
            ),
            strict=True,
        )
    }
    ctrls: dict[str, ControllerResult] = {}
    traces: dict[str, Trace] = {}
    falls: dict[str, float | None] = {}
    for n, ss in specs.items():
        seeds = [sp.seed for sp in ss]
        reason = reasons[n]
        if reason is not None:
            ctrls[n] = skipped(reason, seeds, ss)
            continue
        rs = [results[f"{n}/s{sp.seed}"] for sp in ss]
        rows = [_row(sp.seed, r) for sp, r in zip(ss, rs, strict=True)]
        ctrls[n] = controller_result(gait_metrics(rs), seeds, rs, rows)
        ctrls[n].model = model_info(ss[0])
        if rs[0].trace is not None:
            traces[n] = rs[0].trace
            falls[n] = rs[0].metrics.get("fall_time_s")
    return (
        envelope(
            name,
            title,
            opts=opts,
            protocol=protocol,
            controllers=ctrls,
            wall_s=time.monotonic() - t0,
        ),
        traces,
        falls,
    )


def plain_variants(controllers: Sequence[Controller]) -> list[Variant]:
    """One variant per controller, named after it."""
    return [Variant(c, c) for c in controllers]


def add_gait_checks(result: EvalResult) -> None:
    """E3/E4 claims: CRD's roll RMSE below nominal's (and, for the trot, its mean thrust)."""
    crd, nom = result.controllers.get("crd"), result.controllers.get("nominal")
    if crd is None or nom is None:
        return
    a, b = crd.metrics, nom.metrics
    if not isinstance(a, GaitMetrics) or not isinstance(b, GaitMetrics):
        return
    result.checks["crd_roll_rmse_below_nominal"] = a.roll_rmse_deg < b.roll_rmse_deg
    result.checks["crd_no_fall"] = not a.fell
    if result.eval == "trot":
        result.checks["crd_mean_thrust_below_nominal"] = a.mean_thrust_n < b.mean_thrust_n


TITLES = {  # {hz}: the gait's frequency as configured
    "cat": "E3 cat gait (narrow, {hz:g} Hz, 0.2 m/s): roll RMSE per controller",
    "trot": "E4 normal-width trot ({hz:g} Hz, 0.3 m/s): roll RMSE and mean thrust per controller",
}


def run_gait_eval(
    kind: str,
    opts: RunOptions,
    protocol_overrides: tuple[str, ...] = (),
    only: Sequence[Controller] | None = None,
) -> EvalResult:
    """E3 (``kind="cat"``) or E4 (``"trot"``) from configs/experiments/gaits.yaml, plotted."""
    from thrustwalk.experiments.plots import plot_roll  # noqa: PLC0415 (matplotlib)
    from thrustwalk.experiments.protocol import GaitsProtocol, load_protocol  # noqa: PLC0415

    gaits = load_protocol(GaitsProtocol, "gaits", protocol_overrides, opts.configs_dir)
    protocol: GaitProtocol = getattr(gaits, kind)
    variants = plain_variants(tuple(only) if only else protocol.controllers)
    period_s = gait_period_s(protocol.scenario, opts.overrides, opts.configs_dir)
    title = TITLES[kind].format(hz=1.0 / period_s)
    result, traces, falls = run_gait(kind, title, protocol, variants, opts)
    add_gait_checks(result)
    if traces:
        path = opts.out_dir / f"{kind}_roll.png"
        plot_roll(path, traces, title=result.title, fall_times_s=falls)
        result.plots.append(path.name)
    return result
