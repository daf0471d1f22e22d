"""Push trials that share their start: run the common prefix once, fork at each onset.

The trials of one controller differ only in their push (onset, force, direction), their length
and ``sim.seed`` (which changes nothing while every ``sim.domain`` range is a fixed value). In
lockstep, everything before a trial's onset is therefore the same state sequence for all of
them. :func:`run_forked` runs that prefix ONCE per group with the in-process chain
(``inproc.Chain``) and, at each onset tick, ``os.fork()``s one child per trial that starts
there. A child is an exact copy of the whole process (the PyBullet world, the gait, MPC and CRD
cores, the metrics so far); it schedules its push at the onset through the plant's push
schedule, exactly as the scenario's push would have been, runs to its end (or its fall) and
reports. A forked trial equals a fresh ``run_inproc`` of the same spec, metric for metric
(tests/unit/thrustwalk/experiments/test_forked.py), and a fresh run equals the distributed stack
(tests/integration/test_experiments_eval.py), both checked with the bit-reproducible OSQP
backend of the MPC (proxsuite's last bits vary between identical episodes in any runner). At most ``n_jobs`` children run at a time.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import msgspec
import numpy as np

from shared.config.scenario import PushSpec
from shared.config.sim import DomainConfig
from shared.config.stack import RatesConfig, StackConfig
from shared.messages import Push
from thrustwalk.episode import EpisodeSpec
from thrustwalk.experiments.criteria import PushOutcome, judge_push
from thrustwalk.experiments.inproc import Chain, new_metrics, run_to, summary
from thrustwalk.experiments.results import config_hash
from thrustwalk.experiments.runner import JobResult
from thrustwalk.metrics import EpisodeMetrics, Trace


@dataclass(frozen=True)
class ForkTrial:
    """A push trial: its own spec (for the record), and its push and length as data."""

    key: str
    spec: EpisodeSpec  # the trial as run_inproc / run_episode would run it
    base: EpisodeSpec  # the same without the trial's push and length overrides
    push: PushSpec
    episode_s: float
    keep_trace: bool = False


class _Report(msgspec.Struct):
    metrics: dict[str, Any]
    outcome: PushOutcome | None
    trace: Trace | None
    error: str | None


def domain_is_fixed(d: DomainConfig) -> bool:
    """Every range of ``d`` is a single value (so ``sim.seed`` does not change the plant)."""
    ranges = [d.mass_scale, d.servo_kp_scale, d.thrust_scale, d.latency_ticks, *d.init_xy_offset_m]
    if d.friction is not None:
        ranges.append(d.friction)
    return all(lo == hi for lo, hi in ranges)


def trial_config(base: StackConfig, t: ForkTrial) -> StackConfig:
    """``base`` with the trial's push, length and seed: what ``t.spec.load()`` resolves to."""
    scenario = msgspec.structs.replace(base.scenario, pushes=(t.push,), duration_s=t.episode_s)
    sim = msgspec.structs.replace(base.sim, seed=t.spec.seed)
    return msgspec.structs.replace(base, scenario=scenario, sim=sim)


def fork_tick(start_s: float, rates: RatesConfig) -> int:
    """The control tick to fork a push at: the one whose physics steps contain its first step.

    The plant schedules a push in whole physics steps (``round(start_s * physics_hz)``,
    services/sim/pushes.py), so an onset between two control ticks (2.075 s at 500 Hz) starts
    inside the earlier tick's interval; forking after it would put the push in the past.
    """
    return round(start_s * rates.physics_hz) // rates.physics_per_control


def prefix_config(cfg: StackConfig) -> StackConfig:
    """The shared prefix of a trial: no push (and seed 0 when the seed does not matter)."""
    seed = 0 if domain_is_fixed(cfg.sim.domain) else cfg.sim.seed
    scenario = msgspec.structs.replace(cfg.scenario, pushes=(), duration_s=1.0)
    sim = msgspec.structs.replace(cfg.sim, seed=seed)
    return msgspec.structs.replace(cfg, scenario=scenario, sim=sim)


def _child(chain: Chain, metrics: EpisodeMetrics, t: ForkTrial, cfg: StackConfig) -> _Report:
    p = t.push
    ack = chain.plant.request_push(
        Push(force_world_n=p.force_n, duration_s=p.duration_s, start_s=p.start_s, push_id=t.key)
    )
    if not ack.accepted:
        return _Report({}, None, None, f"push refused: {ack.reason}")
    end_tick = round(t.episode_s * cfg.rates.control_hz)
    stopped, wall_s = run_to(chain, metrics, end_tick, stop_on_fall=True)
    trace = metrics.trace
    assert trace is not None
    outcome = judge_push(
        np.asarray(trace.t_s),
        np.asarray(trace.roll_rad),
        onset_s=p.start_s,
        fall_time_s=metrics.fall_time_s,
    )
    extra = {"wall_s": round(wall_s, 3), "total_wall_s": round(wall_s, 3)}
    m = summary(t.spec, cfg, metrics, chain, **extra, stopped_on_fall=stopped, forked=True)
    return _Report(m, outcome, trace if t.keep_trace else None, None)


def _fork(chain: Chain, metrics: EpisodeMetrics, t: ForkTrial, cfg: StackConfig, out: Path) -> int:
    pid = os.fork()
    if pid:
        return pid
    code = 0  # the child: never returns into the parent's code
    try:
        report = _child(chain, metrics, t, cfg)
    except BaseException as err:
        report, code = _Report({}, None, None, f"{type(err).__name__}: {err}"), 1
    try:
        out.write_bytes(msgspec.json.encode(report))
    finally:
        os._exit(code)


def run_forked(
    trials: Sequence[ForkTrial], *, n_jobs: int, on_done: Callable[[JobResult], None]
) -> list[JobResult]:
    """Run every trial (see the module docstring); results in trial order."""
    cfgs = _configs(trials)
    groups: dict[str, list[ForkTrial]] = {}
    for t in trials:
        groups.setdefault(config_hash(prefix_config(cfgs[t.key])), []).append(t)
    results: dict[str, JobResult] = {}
    running: dict[int, tuple[ForkTrial, Path]] = {}
    with tempfile.TemporaryDirectory(prefix="tw_forked_") as tmp:

        def reap() -> None:
            pid, _ = os.waitpid(-1, 0)
            t, path = running.pop(pid)
            results[t.key] = _result(t, path, cfgs[t.key])
            on_done(results[t.key])

        for group in groups.values():
            base = prefix_config(cfgs[group[0].key])
            chain = Chain(base, group[0].spec.controller)
            metrics = new_metrics(base, keep_trace=True)
            metrics.add(chain.state)
            for tick in sorted({fork_tick(t.push.start_s, base.rates) for t in group}):
                run_to(chain, metrics, tick, stop_on_fall=False)
                for t in (t for t in group if fork_tick(t.push.start_s, base.rates) == tick):
                    while len(running) >= max(n_jobs, 1):
                        reap()
                    path = Path(tmp) / f"{len(results) + len(running)}.json"
                    running[_fork(chain, metrics, t, cfgs[t.key], path)] = (t, path)
            chain.close()
        while running:
            reap()
    return [results[t.key] for t in trials]


def _configs(trials: Sequence[ForkTrial]) -> dict[str, StackConfig]:
    """Each trial's config, derived from its base (loaded once per base); the derivation is
    checked against the spec's own resolution once per base."""
    bases: dict[EpisodeSpec, StackConfig] = {}
    out: dict[str, StackConfig] = {}
    for t in trials:
        key = replace(t.base, seed=0)
        if key not in bases:
            bases[key] = key.load()
            if trial_config(bases[key], t) != t.spec.load():
                raise ValueError(f"{t.key}: its config is not its base's plus push, length, seed")
        out[t.key] = trial_config(bases[key], t)
    return out


def _result(t: ForkTrial, path: Path, cfg: StackConfig) -> JobResult:
    chash = config_hash(cfg)
    try:
        report = msgspec.json.decode(path.read_bytes(), type=_Report)
    except (OSError, msgspec.DecodeError) as err:
        return JobResult(t.key, {}, None, None, chash, error=f"child died: {err}")
    return JobResult(t.key, report.metrics, report.outcome, report.trace, chash, report.error)
