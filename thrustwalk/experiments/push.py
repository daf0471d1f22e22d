"""E2 (the paper's push) and the push sweep: build the trials, run them, aggregate, plot."""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from statistics import mean

from shared.config.scenario import PushSpec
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
from thrustwalk.experiments.criteria import RECOVERY_BAND_DEG, RECOVERY_HOLD_S
from thrustwalk.experiments.grid import PushTrial, e2_trials, sweep_trials
from thrustwalk.experiments.protocol import Controller, PushProtocol
from thrustwalk.experiments.results import ControllerResult, EvalResult, PushMetrics, SweepMetrics
from thrustwalk.experiments.runner import Job, JobResult, run_jobs
from thrustwalk.metrics import Trace


def trial_row(t: PushTrial, r: JobResult) -> dict[str, object]:
    """One episode of a push eval, as reported (the verdict plus the episode's metrics)."""
    m, o = r.metrics, r.outcome
    return {
        "key": t.key,
        "force_n": t.force_n,
        "direction": t.direction,
        "seed": t.seed,
        "onset_s": t.onset_s,
        "fell": o.fell if o else None,
        "recovered": o.recovered if o else None,
        "recovery_time_s": o.recovery_time_s if o else None,
        "max_roll_deg": o.max_roll_deg if o else None,
        "fall_time_s": o.fall_time_s if o else None,
        "pre_push_max_roll_deg": o.pre_push_max_roll_deg if o else None,
        "roll_rmse_deg": m.get("roll_rmse_deg"),
        "mean_thrust_n": m.get("mean_thrust_n"),
        "sim_time_s": m.get("sim_time_s"),
        "wall_s": m.get("total_wall_s"),
        "config_hash": r.config_hash,
        "error": r.error,
    }


def push_metrics(results: Sequence[JobResult]) -> PushMetrics | None:
    """E2 metrics over a controller's seeds (None when no episode ran)."""
    outs = [r.outcome for r in results if r.outcome is not None]
    if not outs:
        return None
    times = [o.recovery_time_s for o in outs if o.recovery_time_s is not None]
    falls = [o.fall_time_s for o in outs if o.fall_time_s is not None]
    return PushMetrics(
        fell=any(o.fell for o in outs),
        recovered=all(o.recovered for o in outs) and len(outs) == len(results),
        recovery_time_s=round(mean(times), 4) if times else None,
        max_roll_deg=max(o.max_roll_deg for o in outs),
        fall_time_s=min(falls) if falls else None,
        n_episodes=len(outs),
        n_recovered=sum(o.recovered for o in outs),
        pre_push_max_roll_deg=max(o.pre_push_max_roll_deg for o in outs),
    )


def _rate(pairs: Sequence[tuple[PushTrial, JobResult]]) -> float:
    done = [r.outcome for _, r in pairs if r.outcome is not None]
    return round(sum(o.recovered for o in done) / len(done), 4) if done else 0.0


def sweep_metrics(pairs: Sequence[tuple[PushTrial, JobResult]]) -> SweepMetrics:
    """Success rate overall, per force, per direction and per (force, direction)."""
    outs = [r.outcome for _, r in pairs if r.outcome is not None]
    forces = sorted({t.force_n for t, _ in pairs})
    dirs = list(dict.fromkeys(t.direction for t, _ in pairs))
    times = [o.recovery_time_s for o in outs if o.recovery_time_s is not None]
    return SweepMetrics(
        success_rate=_rate(pairs),
        n_episodes=len(pairs),
        n_recovered=sum(o.recovered for o in outs),
        n_fell=sum(o.fell for o in outs),
        n_errors=len(pairs) - len(outs),
        by_force={f"{f:g}": _rate([p for p in pairs if p[0].force_n == f]) for f in forces},
        by_direction={d: _rate([p for p in pairs if p[0].direction == d]) for d in dirs},
        by_force_direction={
            f"{f:g}": {
                d: _rate([p for p in pairs if p[0].force_n == f and p[0].direction == d])
                for d in dirs
            }
            for f in forces
        },
        mean_recovery_time_s=round(mean(times), 4) if times else None,
    )


def _run(
    trials: list[PushTrial], protocol: PushProtocol, opts: RunOptions, desc: str, trace: bool
) -> dict[Controller, tuple[list[PushTrial], list[JobResult], str | None]]:
    """Run every trial of every available controller; note why the others could not run."""
    by_ctrl: dict[Controller, list[PushTrial]] = {}
    for t in trials:
        by_ctrl.setdefault(t.controller, []).append(t)
    reasons = {
        c: unavailable(ts[0].spec(protocol.scenario, opts.overrides, opts.configs_dir))
        for c, ts in by_ctrl.items()
    }
    runnable = [t for t in trials if reasons[t.controller] is None]
    results = _execute(runnable, protocol, opts, desc, trace)
    done = {t.key: r for t, r in zip(runnable, results, strict=True)}
    return {
        c: (ts, [done[t.key] for t in ts if t.key in done], reasons[c]) for c, ts in by_ctrl.items()
    }


def _execute(
    trials: list[PushTrial], protocol: PushProtocol, opts: RunOptions, desc: str, trace: bool
) -> list[JobResult]:
    """inproc: shared prefixes, forked at each onset (forked.py); stack: one run_episode each.

    On a cluster (``opts.scheduler``) every trial is its own task, an inproc one a fresh
    ``run_inproc`` (equal to its forked run, metric for metric: test_forked.py).
    """
    extra = opts.overrides
    if opts.backend == "stack" or opts.scheduler is not None:
        jobs = [
            Job(t.key, t.spec(protocol.scenario, extra, opts.configs_dir), t.onset_s, trace)
            for t in trials
        ]
        return run_jobs(
            jobs,
            backend=opts.backend,
            n_jobs=opts.n_jobs,
            scheduler=opts.scheduler,
            desc=desc,
            progress=opts.progress,
        )
    import tqdm  # noqa: PLC0415

    from thrustwalk.experiments.forked import ForkTrial, run_forked  # noqa: PLC0415

    tqdm.tqdm.monitor_interval = 0  # no monitor thread in a process that forks
    forks = [
        ForkTrial(
            key=t.key,
            spec=t.spec(protocol.scenario, extra, opts.configs_dir),
            base=EpisodeSpec(
                scenario=protocol.scenario,
                controller=t.controller,
                seed=t.seed,
                overrides=extra,
                configs_dir=opts.configs_dir,
            ),
            push=PushSpec(start_s=t.onset_s, duration_s=t.duration_s, force_n=t.force_vector_n),
            episode_s=t.episode_s,
            keep_trace=trace,
        )
        for t in trials
    ]
    t0 = time.monotonic()
    with tqdm.tqdm(total=len(forks), desc=desc, unit="ep", disable=not opts.progress) as bar:

        def done(r: JobResult) -> None:
            if r.error is not None:
                bar.write(f"{r.key}: FAILED: {r.error}")
            bar.update(1)

        out = run_forked(forks, n_jobs=opts.n_jobs, on_done=done)
    failed = sum(r.error is not None for r in out)
    print(
        f"{desc}: {len(out)} episodes ({failed} failed) in {time.monotonic() - t0:.0f} s with "
        f"{opts.n_jobs} job(s), backend inproc (shared prefix, forked at each onset)",
        file=sys.stderr,
    )
    return out


def _controllers(
    protocol: PushProtocol, only: Sequence[Controller] | None
) -> tuple[Controller, ...]:
    return tuple(only) if only else protocol.controllers


def run_e2(
    protocol: PushProtocol, opts: RunOptions, only: Sequence[Controller] | None = None
) -> EvalResult:
    """E2: the paper's push for every controller; plots the first seed's roll traces."""
    t0 = time.monotonic()
    period = gait_period_s(protocol.scenario, opts.overrides, opts.configs_dir)
    trials = e2_trials(protocol, _controllers(protocol, only), period)
    ran = _run(trials, protocol, opts, "eval push", trace=True)
    ctrls: dict[str, ControllerResult] = {}
    traces: dict[str, Trace] = {}
    falls: dict[str, float | None] = {}
    for c, (ts, results, reason) in ran.items():
        specs = [t.spec(protocol.scenario, opts.overrides, opts.configs_dir) for t in ts]
        seeds = [t.seed for t in ts]
        if reason is not None:
            ctrls[c] = skipped(reason, seeds, specs)
            continue
        rows = [trial_row(t, r) for t, r in zip(ts, results, strict=True)]
        ctrls[c] = controller_result(push_metrics(results), seeds, results, rows)
        ctrls[c].model = model_info(specs[0])
        first = results[0]
        if first.trace is not None and ts[0].onset_s == trials[0].onset_s:
            traces[c], falls[c] = first.trace, first.metrics.get("fall_time_s")
    title = (
        f"E2 push: trot, {protocol.e2.force_n:g} N along {protocol.e2.direction} for "
        f"{protocol.duration_s:g} s at {protocol.onset_s:g} s; recovered = no fall and |roll| "
        f"back within {RECOVERY_BAND_DEG:g}° for {RECOVERY_HOLD_S:g} s"
    )
    res = envelope(
        "push", title, opts=opts, protocol=protocol, controllers=ctrls, wall_s=time.monotonic() - t0
    )
    crd = ctrls.get("crd")
    if crd is not None and isinstance(crd.metrics, PushMetrics):
        res.checks["crd_recovers"] = crd.metrics.recovered
    if traces:
        from thrustwalk.experiments.plots import plot_roll  # noqa: PLC0415 (matplotlib)

        onset = trials[0].onset_s
        plot = plot_roll(
            opts.out_dir / "push_roll.png",
            traces,
            title=title,
            window_s=(onset, onset + protocol.duration_s),
            band_deg=RECOVERY_BAND_DEG,
            fall_times_s=falls,
        )
        res.plots.append(plot.name)
    return res


def run_sweep(
    protocol: PushProtocol, opts: RunOptions, only: Sequence[Controller] | None = None
) -> EvalResult:
    """The sweep: success rate over force x direction x seed per controller."""
    t0 = time.monotonic()
    period = gait_period_s(protocol.scenario, opts.overrides, opts.configs_dir)
    trials = sweep_trials(protocol, _controllers(protocol, only), period)
    ran = _run(trials, protocol, opts, "eval sweep", trace=False)
    ctrls: dict[str, ControllerResult] = {}
    for c, (ts, results, reason) in ran.items():
        specs = [t.spec(protocol.scenario, opts.overrides, opts.configs_dir) for t in ts]
        seeds = [t.seed for t in ts]
        if reason is not None:
            ctrls[c] = skipped(reason, seeds, specs)
            continue
        pairs = list(zip(ts, results, strict=True))
        rows = [trial_row(t, r) for t, r in pairs]
        ctrls[c] = controller_result(sweep_metrics(pairs), seeds, results, rows)
        ctrls[c].model = model_info(specs[0])
    g = protocol.sweep
    title = (
        f"Push sweep: {len(g.forces_n)} forces {min(g.forces_n):g}-{max(g.forces_n):g} N x "
        f"{len(g.directions)} directions x {len(g.seeds)} seeds, {protocol.duration_s:g} s"
    )
    res = envelope(
        "sweep",
        title,
        opts=opts,
        protocol=protocol,
        controllers=ctrls,
        wall_s=time.monotonic() - t0,
    )
    res.checks.update(sweep_checks(ctrls))
    from thrustwalk.experiments.plots import plot_sweep  # noqa: PLC0415 (matplotlib)

    res.plots.append(plot_sweep(opts.out_dir / "sweep_success.png", res).name)
    return res


def sweep_checks(ctrls: dict[str, ControllerResult]) -> dict[str, bool]:
    """The issue's claims: CRD >= nominal at every force, and > nominal over the sweep."""
    crd, nom = ctrls.get("crd"), ctrls.get("nominal")
    if crd is None or nom is None:
        return {}
    a, b = crd.metrics, nom.metrics
    if not isinstance(a, SweepMetrics) or not isinstance(b, SweepMetrics):
        return {}
    return {
        "crd_ge_nominal_every_force": all(a.by_force[f] >= b.by_force[f] for f in b.by_force),
        "crd_gt_nominal_overall": a.success_rate > b.success_rate,
    }
