"""Is the live robot the validated robot? Push the realtime stack like the sweep, judge it alike.

The stack is the one users run (``thrustwalk up``, realtime, trot, CRD MPC; started by
``thrustwalk.experiments.live_stack.LiveStack``). The pushes are ``thrustwalk push``'s: a
``Push`` on ``disturbance/push_request`` starting at the next tick, answered by the plant's
``PushAck`` (whose ``start_s`` is the onset). Each trial is judged by
``thrustwalk.experiments.criteria.judge_push`` on the roll trace of the states the plant
published, with the fall detector of ``thrustwalk.metrics.EpisodeMetrics``: the sweep's own
functions, on the same clock (sim time).

The protocol follows the sweep's (``configs/experiments/push.yaml``, ``PushProtocol``):

* a trial's trace starts with a fresh episode (the plant reset through ``control/reset``) that
  trots ``onset_s`` before the push, as every sweep trial does, or, after a recovered trial,
  where that trial's trace ended (the robot kept trotting);
* before each push a random wait, uniform over one gait period (seeded), so the pushes land at
  random phases of the gait;
* force ``force_n`` for ``duration_s`` in a random one of the sweep's directions (±x, ±y,
  seeded); by default the direction turns with the robot's yaw at the push (``frame:
  heading``), since the sweep pushes at ~2 s when the robot still faces world x; ``frame:
  world`` pushes along the world axes as given;
* the trial ends ``window_s`` after the push ended (the sweep's episode end), or at a fall
  (fell is final: the in-process sweep also stops there), and a trial that fell is followed by
  a reset.

The lockstep rate to compare with is read from the sweep's results at the same force for the
CRD controller (``SWEEP_SOURCES``: the 40-onset sweep first), with its n, its source and the
model it ran; both rates get Wilson 95 % intervals and a two-sided Fisher exact p.
"""

from __future__ import annotations

import json
import math
import os
import random
import threading
import time
import uuid
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Literal

import msgspec
import numpy as np

from shared.config import CONFIGS_DIR
from shared.config.robot import load_robot_params
from shared.launcher import wait_until
from shared.messages import (
    CrdPrediction,
    Health,
    MpcDiagnostics,
    Push,
    ResetRequest,
    RobotState,
)
from shared.topics import (
    CRD_PREDICTION,
    GAIT_PHASE,
    HEALTH,
    MPC_DIAGNOSTICS,
    PUSH_REQUEST,
    RESET,
    STATE,
)
from thrustwalk.experiments.criteria import PushOutcome, judge_push
from thrustwalk.experiments.grid import DIRECTIONS
from thrustwalk.experiments.live_stack import LiveStack, fallback_kind, health_delta, reason_key
from thrustwalk.experiments.protocol import Direction, PushProtocol
from thrustwalk.metrics import EpisodeMetrics

Frame = Literal["heading", "world"]
RESULTS_DIR = CONFIGS_DIR.parent / "docs" / "results"
#: Where the lockstep rate at a force is read from, first one with trials at that force.
SWEEP_SOURCES = (RESULTS_DIR / "sweep40" / "crd.json", RESULTS_DIR / "sweep.json")
#: The stack of the check: as ``thrustwalk up`` with the trot and the CRD MPC, for ever.
STACK_SETS = ("scenario=scenarios/trot.yaml", "mpc.mode=crd", "scenario.duration_s=100000")
_MIN_RTF = 0.05  # a trial taking longer than this much wall time per sim second is a failure


@dataclass(frozen=True)
class LivePushPlan:
    """What to send: how many pushes, how strong, from which seed, in which frame."""

    pushes: int = 25
    force_n: float = 25.0
    seed: int = 0
    frame: Frame = "heading"
    reset_each: bool = False  # reset before every push (each trial a fresh episode)


@dataclass
class LiveTrial:
    """One push and its verdict (times in sim seconds of the plant's clock)."""

    index: int
    direction: Direction
    wait_s: float
    force_world_n: tuple[float, float, float] = (0.0, 0.0, 0.0)
    reset_before: bool = False
    onset_s: float | None = None
    yaw_deg: float | None = None
    gait_phase_fl: float | None = None
    fell: bool | None = None
    recovered: bool | None = None
    recovery_time_s: float | None = None
    max_roll_deg: float | None = None
    pre_push_max_roll_deg: float | None = None
    fall_time_s: float | None = None
    fell_before_onset: bool = False
    states: int = 0
    error: str | None = None


def plan_trials(
    plan: LivePushPlan, directions: Sequence[Direction], period_s: float
) -> list[LiveTrial]:
    """Directions and pre-push waits of every trial, drawn from ``plan.seed``."""
    rng = random.Random(plan.seed)
    return [
        LiveTrial(
            index=i,
            direction=rng.choice(list(directions)),
            wait_s=round(rng.uniform(0.0, period_s), 4),
        )
        for i in range(plan.pushes)
    ]


def push_vector(
    direction: Direction, force_n: float, yaw_rad: float, frame: Frame
) -> tuple[float, float, float]:
    """The world-frame force of a push along ``direction`` (turned by ``yaw_rad`` in the
    heading frame)."""
    ux, uy, _ = DIRECTIONS[direction]
    if frame == "heading":
        c, s = math.cos(yaw_rad), math.sin(yaw_rad)
        ux, uy = c * ux - s * uy, s * ux + c * uy
    return (round(force_n * ux, 9) + 0.0, round(force_n * uy, 9) + 0.0, 0.0)


def wilson95(k: int, n: int) -> tuple[float, float] | None:
    """The Wilson score 95 % interval of k successes in n (None for n = 0)."""
    if n == 0:
        return None
    z = 1.959963984540054
    p = k / n
    den = 1 + z * z / n
    mid = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (round(mid - half, 4), round(mid + half, 4))


def fisher_p(k1: int, n1: int, k2: int, n2: int) -> float | None:
    """Two-sided Fisher exact p of two success rates (None when either n is 0)."""
    if n1 == 0 or n2 == 0:
        return None
    from scipy.stats import fisher_exact  # noqa: PLC0415

    res = fisher_exact([[k1, n1 - k1], [k2, n2 - k2]])
    return round(float(res.pvalue), 4)


def sweep_rate(
    force_n: float, controller: str = "crd", sources: Sequence[Path] = SWEEP_SOURCES
) -> dict[str, Any]:
    """The lockstep sweep's success at ``force_n`` for ``controller``, from the first source
    with such trials: n, recovered, rate, per direction, source, command, model."""
    tried = []
    for path in sources:
        tried.append(str(path))
        if not path.exists():
            continue
        doc = json.loads(path.read_text())
        ctrl = doc.get("controllers", {}).get(controller) or {}
        rows = [
            r
            for r in ctrl.get("episodes", [])
            if r.get("force_n") == force_n and r.get("recovered") is not None
        ]
        if not rows:
            continue
        k = sum(bool(r["recovered"]) for r in rows)
        by_dir: dict[str, list[int]] = {}
        for r in rows:
            by_dir.setdefault(r["direction"], []).append(bool(r["recovered"]))
        root = CONFIGS_DIR.parent
        return {
            "success_rate": round(k / len(rows), 4),
            "n": len(rows),
            "n_recovered": k,
            "wilson95": wilson95(k, len(rows)),
            "by_direction": {d: round(sum(v) / len(v), 4) for d, v in by_dir.items()},
            "source": str(path.relative_to(root)) if path.is_relative_to(root) else str(path),
            "command": " ".join(doc.get("command", [])),
            "backend": doc.get("backend"),
            "model_id": (ctrl.get("model") or {}).get("model_id"),
            "onsets_per_cell": (doc.get("protocol") or {}).get("phases"),
        }
    raise FileNotFoundError(f"no {controller} sweep trials at {force_n:g} N in {tried}")


class StateFeed:
    """The state stream, the newest gait phase, CRD model and Health, for the trial loop."""

    def __init__(self, stack: LiveStack) -> None:
        assert stack.bus is not None
        self._cond = threading.Condition()
        self.latest: RobotState | None = None
        self.metrics: EpisodeMetrics | None = None
        self._after_reset = False
        self.health: dict[str, Health] = {}
        bus = stack.bus
        self.phase = bus.latest(GAIT_PHASE)
        self.crd = bus.latest(CRD_PREDICTION)
        self.fallbacks: Counter[str] = Counter()  # the MPC's, by kind (missing, late, other)
        self.fallback_reasons: Counter[str] = Counter()
        bus.subscribe(STATE, self._on_state)
        bus.subscribe(HEALTH, self._on_health, service="*")
        bus.subscribe(MPC_DIAGNOSTICS, self._on_diag)

    def _on_state(self, s: RobotState) -> None:
        with self._cond:
            if self._after_reset:
                if s.tick > 50:  # still in flight from before the reset
                    return
                self._after_reset = False
            self.latest = s
            if self.metrics is not None:
                self.metrics.add(s)
            self._cond.notify_all()

    def _on_health(self, h: Health) -> None:
        with self._cond:
            self.health[h.service] = h

    def _on_diag(self, d: MpcDiagnostics) -> None:
        if d.fallback_reason:
            with self._cond:
                self.fallbacks[fallback_kind(d.fallback_reason)] += 1
                self.fallback_reasons[reason_key(d.fallback_reason)] += 1

    def begin(self, stand_height_m: float) -> EpisodeMetrics:
        """A new trial's accumulator, fed from the newest state on."""
        with self._cond:
            self.metrics = EpisodeMetrics(stand_height_m, keep_trace=True)
            if self.latest is not None:
                self.metrics.add(self.latest)
            return self.metrics

    def end(self) -> None:
        """Stop feeding the trial's accumulator (it may be read from now on)."""
        with self._cond:
            self.metrics = None

    def mark_reset(self) -> None:
        """The plant was reset: drop states from before it, wait for the new episode's."""
        with self._cond:
            self._after_reset = True
            self.latest = None

    def wait(
        self,
        until: Callable[[RobotState | None], bool],
        timeout_s: float,
        alive: Callable[[], None],
    ) -> RobotState:
        """Block until ``until(latest)``; TimeoutError after ``timeout_s`` of wall time.
        ``alive()`` runs between waits (it raises when the stack stopped)."""
        deadline = time.monotonic() + timeout_s
        while True:
            with self._cond:
                if until(self.latest):
                    assert self.latest is not None
                    return self.latest
                self._cond.wait(min(max(deadline - time.monotonic(), 0.0), 0.5))
                if until(self.latest):
                    assert self.latest is not None
                    return self.latest
                t = self.latest.t_s if self.latest is not None else None
            alive()
            if time.monotonic() > deadline:
                raise TimeoutError(f"the state stream stalled (sim time {t} s)")

    def wait_sim(
        self, t_s: float, alive: Callable[[], None], stop: Callable[[], bool] = lambda: False
    ) -> RobotState:
        """Block until the plant's clock reaches ``t_s`` (or ``stop()``)."""
        now = self.latest.t_s if self.latest is not None else 0.0
        timeout = 60.0 + max(0.0, t_s - now) / _MIN_RTF
        return self.wait(lambda s: s is not None and (s.t_s >= t_s or stop()), timeout, alive)

    def health_snapshot(self) -> dict[str, Health]:
        """The newest Health of every service."""
        with self._cond:
            return dict(self.health)


@dataclass
class LivePushResult:
    """Everything the check reports."""

    live: dict[str, Any]
    lockstep_sweep: dict[str, Any]
    comparison: dict[str, Any]
    realtime: dict[str, Any]
    trials: list[LiveTrial] = field(default_factory=list)
    wall_s: float = 0.0

    def to_json(self) -> dict[str, Any]:
        """The ``--json`` object."""
        return {
            "eval": "live_push",
            "live": self.live,
            "lockstep_sweep": self.lockstep_sweep,
            "comparison": self.comparison,
            "realtime": self.realtime,
            "trials": [asdict(t) for t in self.trials],
            "wall_s": round(self.wall_s, 1),
        }


def _validated(push: Push) -> Push:
    """``push`` through the decoder, as ``thrustwalk push`` sends it (the field constraints)."""
    return msgspec.json.decode(msgspec.json.encode(push), type=Push)


def run_trial(
    stack: LiveStack,
    feed: StateFeed,
    trial: LiveTrial,
    *,
    protocol: PushProtocol,
    plan: LivePushPlan,
    stand_height_m: float,
) -> PushOutcome | None:
    """One push on the running stack, judged; None when the plant refused it."""
    assert stack.bus is not None
    bus, alive = stack.bus, stack.check_running
    if trial.reset_before:
        feed.mark_reset()  # from now on only the new episode's states
    metrics = feed.begin(stand_height_m)
    try:
        if trial.reset_before:
            reply = bus.request(RESET, ResetRequest(seed=0), timeout_s=10.0)
            if not reply.ok:
                raise RuntimeError(f"reset refused: {reply.reason}")
        start = feed.wait(lambda s: s is not None, 60.0, alive)
        ready = protocol.onset_s if trial.reset_before else start.t_s
        now = feed.wait_sim(ready + trial.wait_s, alive)
        yaw = now.base_rpy_rad[2]
        force = push_vector(trial.direction, plan.force_n, yaw, plan.frame)
        phase = feed.phase.get()
        trial.force_world_n = force
        trial.yaw_deg = round(math.degrees(yaw), 2)
        trial.gait_phase_fl = round(phase.phase[0], 3) if phase is not None else None
        push = _validated(
            Push(
                force_world_n=force,
                duration_s=protocol.duration_s,
                push_id=f"live-{trial.index}-{uuid.uuid4().hex[:6]}",
            )
        )
        ack = bus.request(PUSH_REQUEST, push, timeout_s=10.0)
        if not ack.accepted:
            trial.error = f"refused: {ack.reason}"
            return None
        trial.onset_s = ack.start_s
        end_s = ack.start_s + protocol.duration_s + protocol.window_s
        feed.wait_sim(end_s, alive, stop=lambda: metrics.fall_time_s is not None)
    finally:
        feed.end()
    trace = metrics.trace
    assert trace is not None
    outcome = judge_push(
        np.asarray(trace.t_s),
        np.asarray(trace.roll_rad),
        onset_s=ack.start_s,
        fall_time_s=metrics.fall_time_s,
    )
    trial.fell, trial.recovered = outcome.fell, outcome.recovered
    trial.recovery_time_s = outcome.recovery_time_s
    trial.max_roll_deg = outcome.max_roll_deg
    trial.pre_push_max_roll_deg = outcome.pre_push_max_roll_deg
    trial.fall_time_s = outcome.fall_time_s
    trial.fell_before_onset = outcome.fall_time_s is not None and outcome.fall_time_s < ack.start_s
    trial.states = len(trace.t_s)
    return outcome


def run_live_push(
    plan: LivePushPlan,
    protocol: PushProtocol,
    *,
    overrides: tuple[str, ...] = (),
    configs_dir: Path = CONFIGS_DIR,
    sweep_sources: Sequence[Path] = SWEEP_SOURCES,
    log_out: Any = None,
    progress: Callable[[LiveTrial], None] | None = None,
) -> LivePushResult:
    """Start the stack, run every trial, stop the stack; the two rates side by side."""
    baseline = sweep_rate(plan.force_n, "crd", sweep_sources)  # fail before starting anything
    t0 = time.monotonic()
    with LiveStack(
        (*STACK_SETS, *overrides), robot="live_push", log_out=log_out, configs_dir=configs_dir
    ) as stack:
        cfg = stack.cfg
        stand_m = load_robot_params(cfg.path(cfg.robot_model)).stand.base_height_m
        period = 1.0 / cfg.gait.gaits[cfg.scenario.gait].frequency_hz
        trials = plan_trials(plan, protocol.sweep.directions, period)
        feed = StateFeed(stack)
        wait_until(lambda: {cfg.plant, "mpc"} <= set(feed.health_snapshot()), 30.0)
        h0 = feed.health_snapshot()
        need_reset = True  # the first trial starts a fresh episode, as every sweep trial does
        for trial in trials:
            trial.reset_before = need_reset or plan.reset_each
            try:
                outcome = run_trial(
                    stack, feed, trial, protocol=protocol, plan=plan, stand_height_m=stand_m
                )
            except (TimeoutError, RuntimeError) as err:
                trial.error = f"{type(err).__name__}: {err}"
                stack.check_running()
                outcome = None
            need_reset = outcome is None or outcome.fell
            if progress is not None:
                progress(trial)
        time.sleep(0.6)
        h1 = feed.health_snapshot()
        crd: CrdPrediction | None = feed.crd.get()
        live_model = crd.model_id if crd is not None else None
    judged = [t for t in trials if t.recovered is not None]
    k = sum(bool(t.recovered) for t in judged)
    live = {
        "success_rate": round(k / len(judged), 4) if judged else None,
        "n": len(judged),
        "n_recovered": k,
        "n_fell": sum(bool(t.fell) for t in judged),
        "n_not_judged": len(trials) - len(judged),
        "resets": sum(t.reset_before for t in trials),
        "wilson95": wilson95(k, len(judged)),
        "force_n": plan.force_n,
        "duration_s": protocol.duration_s,
        "window_s": protocol.window_s,
        "frame": plan.frame,
        "seed": plan.seed,
        "directions": {d: sum(t.direction == d for t in judged) for d in protocol.sweep.directions},
        "model_id": live_model,
        "command_stack": "thrustwalk up " + " ".join(f"--set {s}" for s in STACK_SETS + overrides),
    }
    ticks = health_delta(h0, h1, cfg.plant, "handled")
    overruns = health_delta(h0, h1, cfg.plant, "overruns")
    realtime = {
        "ticks": ticks,
        "overrun_fraction": round(overruns / ticks, 4) if ticks and overruns is not None else None,
        "skipped_ticks": health_delta(h0, h1, cfg.plant, "skipped_ticks"),
        "mpc_fallbacks": health_delta(h0, h1, "mpc", "fallbacks"),
        "mpc_fallbacks_by_kind": dict(feed.fallbacks),  # missing / late prediction, or the gate
        "mpc_fallback_reasons": dict(feed.fallback_reasons.most_common(5)),
        "mpc_solves": health_delta(h0, h1, "mpc", "solves"),
        "load1": round(os.getloadavg()[0], 2),
    }
    comparison = {
        "live_minus_lockstep": round(live["success_rate"] - baseline["success_rate"], 4)
        if live["success_rate"] is not None
        else None,
        "fisher_p_two_sided": fisher_p(k, len(judged), baseline["n_recovered"], baseline["n"]),
        "same_model": live_model == baseline["model_id"] if live_model else None,
    }
    return LivePushResult(live, baseline, comparison, realtime, trials, time.monotonic() - t0)
