"""The e-stop while trotting: a controlled stop at every phase of the stride, then trotting again.

For each of ``phases`` engagement ticks spread evenly over one gait period, starting at the
first cycle boundary of the front-left leg after ``settle_s``, the e-stop is engaged through the
in-process chain (:meth:`~thrustwalk.experiments.inproc.Chain.estop`: the plant's inbox, the gait
and the MPC get it as they get ``control/estop`` from the bus), held for ``hold_s``, released,
and the run goes on for ``after_s``. Lockstep and deterministic: the trials share their trot up
to each engagement tick, which runs once; each trial is a ``fork()`` of it there (as the push
sweep's trials, thrustwalk/experiments/forked.py).

Judged per trial (:func:`judge`):

* stopped: from the engagement to the release the base stays above ``min_height_fraction`` of
  the stand height, no link but a foot touches the ground, and |roll| and |pitch| stay below
  ``max_tilt_deg``: it stands (or crouches) on its legs, never on the body.
* resumed: after the release no fall (:mod:`thrustwalk.metrics`), and the forward velocity (yaw
  frame) averaged over ``window_s`` reaches ``resume_fraction`` of the trot's own average over
  the ``window_s`` before the engagement, within ``resume_limit_s`` of the release. The trot's
  own average, not the command: the 3 Hz trot commanded 0.3 m/s makes ~0.2 m/s in the sim.
"""

from __future__ import annotations

import dataclasses
import math
import os
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import msgspec
import numpy as np
import numpy.typing as npt

from shared.config import CONFIGS_DIR
from shared.config.robot import load_robot_params
from shared.config.stack import StackConfig
from shared.messages import RobotState
from thrustwalk.episode import EpisodeSpec
from thrustwalk.experiments.inproc import Chain, new_metrics
from thrustwalk.experiments.protocol import Controller

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class EStopProtocol:
    """What an e-stop trial is (see the module docstring); times in seconds of sim time."""

    scenario: str = "trot"
    controller: Controller = "crd"
    phases: int = 20
    settle_s: float = 4.0
    hold_s: float = 2.0
    after_s: float = 4.0
    min_height_fraction: float = 0.7
    max_tilt_deg: float = 20.0
    window_s: float = 1.0
    resume_fraction: float = 0.9
    resume_limit_s: float = 3.0
    overrides: tuple[str, ...] = ()
    configs_dir: Path = field(default=CONFIGS_DIR)


class Trace(msgspec.Struct, frozen=True, kw_only=True):
    """One trial's states from the engagement on, as columns (one entry per tick)."""

    t_s: list[float]
    height_m: list[float]
    roll_rad: list[float]
    pitch_rad: list[float]
    forward_m_s: list[float]  # base velocity along the heading (yaw frame x)
    body_contacts: list[int]  # ground contact points on links other than the feet


class Trial(msgspec.Struct, frozen=True, kw_only=True):
    """One trial's outcome (see :func:`judge`)."""

    index: int
    phase: float  # front-left leg's gait phase in the last command before the engagement
    engage_s: float
    release_s: float
    reference_m_s: float  # the trot's own forward velocity over window_s before the engagement
    min_height_m: float  # engagement -> release
    release_height_m: float
    max_roll_deg: float
    max_pitch_deg: float
    body_contacts: int  # most non-foot ground contact points in one tick, engagement -> release
    stopped: bool
    fell_after: bool
    max_tilt_after_deg: float | None  # None: it fell before the release
    resume_s: float | None  # release -> the end of the first window at resume_fraction
    resumed: bool
    ok: bool
    dropped: dict[str, int]
    error: str | None = None


class Result(msgspec.Struct, frozen=True, kw_only=True):
    """Every trial, and the counts."""

    scenario: str
    controller: str
    command_m_s: float
    stand_height_m: float
    estop: dict[str, object]  # sim.safety's e-stop settings in force
    protocol: dict[str, object]
    trials: list[Trial]
    passed: int


def forward_speed(state: RobotState) -> float:
    """Base velocity along the heading [m/s] (the world velocity rotated by -yaw)."""
    yaw = state.base_rpy_rad[2]
    vx, vy, _ = state.base_lin_vel_m_s
    return math.cos(yaw) * vx + math.sin(yaw) * vy


def window_means(t_s: FloatArray, v: FloatArray, window_s: float) -> FloatArray:
    """Mean of ``v`` over the ``window_s`` ending at each sample (NaN while not yet full)."""
    out = np.full(len(v), np.nan)
    if not len(v):
        return out
    csum = np.concatenate(([0.0], np.cumsum(v)))
    start = np.searchsorted(t_s, t_s - window_s + 1e-9)
    full = t_s - t_s[0] >= window_s - 1e-9
    counts = np.arange(1, len(v) + 1) - start
    means = (csum[1:] - csum[start]) / np.maximum(counts, 1)
    out[full] = means[full]
    return out


def judge(
    tr: Trace,
    *,
    index: int,
    phase: float,
    release_s: float,
    reference_m_s: float,
    stand_height_m: float,
    fell_after: bool,
    protocol: EStopProtocol,
    dropped: dict[str, int],
) -> Trial:
    """A trial's outcome from its trace (see the module docstring)."""
    t = np.asarray(tr.t_s)
    h, roll, pitch = (np.asarray(a) for a in (tr.height_m, tr.roll_rad, tr.pitch_rad))
    body = np.asarray(tr.body_contacts)
    stop = t <= release_s + 1e-9
    after = ~stop
    max_roll = math.degrees(float(np.abs(roll[stop]).max()))
    max_pitch = math.degrees(float(np.abs(pitch[stop]).max()))
    min_h = float(h[stop].min())
    release_h = float(h[stop][-1])
    contacts = int(body[stop].max())
    stopped = bool(
        min_h > protocol.min_height_fraction * stand_height_m
        and contacts == 0
        and max(max_roll, max_pitch) < protocol.max_tilt_deg
    )
    tilt_after = np.maximum(np.abs(roll[after]), np.abs(pitch[after]))
    max_tilt_after = math.degrees(float(tilt_after.max())) if tilt_after.size else None
    means = window_means(t[after], np.asarray(tr.forward_m_s)[after], protocol.window_s)
    reached = np.flatnonzero(means >= protocol.resume_fraction * reference_m_s)
    resume_s = float(t[after][reached[0]] - release_s) if reached.size else None
    resumed = bool(
        not fell_after and resume_s is not None and resume_s <= protocol.resume_limit_s + 1e-9
    )
    return Trial(
        index=index,
        phase=round(phase, 4),
        engage_s=round(float(t[0]), 4),
        release_s=round(release_s, 4),
        reference_m_s=round(reference_m_s, 4),
        min_height_m=round(min_h, 4),
        release_height_m=round(release_h, 4),
        max_roll_deg=round(max_roll, 2),
        max_pitch_deg=round(max_pitch, 2),
        body_contacts=contacts,
        stopped=stopped,
        fell_after=fell_after,
        max_tilt_after_deg=None if max_tilt_after is None else round(max_tilt_after, 2),
        resume_s=None if resume_s is None else round(resume_s, 3),
        resumed=resumed,
        ok=stopped and resumed,
        dropped=dropped,
    )


def _phase(chain: Chain) -> float:
    reply = chain.gait.last_reply if chain.gait is not None else None
    return float(reply.phase.phase[0]) if reply is not None else math.nan


def _trial(
    chain: Chain,
    *,
    index: int,
    reference_m_s: float,
    cfg: StackConfig,
    protocol: EStopProtocol,
    stand_height_m: float,
) -> Trial:
    """Engage now, hold, release, run on (the child's side of the fork)."""
    hz = cfg.rates.control_hz
    phase = _phase(chain)
    state = chain.state
    release_tick = state.tick + round(protocol.hold_s * hz)
    end_tick = release_tick + round(protocol.after_s * hz)
    cols: dict[str, list[float] | list[int]] = {k: [] for k in Trace.__struct_fields__}
    metrics = new_metrics(cfg, keep_trace=False)

    def record(s: RobotState) -> None:
        roll, pitch, _ = s.base_rpy_rad
        for key, value in (
            ("t_s", s.t_s),
            ("height_m", s.base_pos_m[2]),
            ("roll_rad", roll),
            ("pitch_rad", pitch),
            ("forward_m_s", forward_speed(s)),
            ("body_contacts", chain.plant.other_contacts),
        ):
            cols[key].append(value)  # type: ignore[arg-type]

    record(state)
    chain.estop(True, "eval estop")
    while state.tick < end_tick:
        if state.tick == release_tick:
            chain.estop(False)
        state = chain.step(state)
        record(state)
        if state.tick > release_tick:
            metrics.add(state)
        tilt = max(abs(state.base_rpy_rad[0]), abs(state.base_rpy_rad[1]))
        if tilt > math.radians(60.0) or metrics.fall_time_s is not None:
            break  # fallen (before or after the release): the rest is lying on the ground
    tr = Trace(**cols)  # type: ignore[arg-type]
    return judge(
        tr,
        index=index,
        phase=phase,
        release_s=release_tick / hz,
        reference_m_s=reference_m_s,
        stand_height_m=stand_height_m,
        fell_after=metrics.fall_time_s is not None or state.tick < end_tick,
        protocol=protocol,
        dropped=chain.drops.snapshot(),
    )


def _fork(run: Callable[[], Trial], index: int, out: Path) -> int:
    pid = os.fork()
    if pid:
        return pid
    code = 0  # the child: never returns into the parent's code
    try:
        report = run()
    except BaseException as err:
        report = _failed(index, f"{type(err).__name__}: {err}")
        code = 1
    try:
        out.write_bytes(msgspec.json.encode(report))
    finally:
        os._exit(code)


def _failed(index: int, error: str) -> Trial:
    """A trial whose child failed: nothing measured (zeros; JSON has no NaN), ``error`` says why."""
    return Trial(
        index=index,
        phase=0.0,
        engage_s=0.0,
        release_s=0.0,
        reference_m_s=0.0,
        min_height_m=0.0,
        release_height_m=0.0,
        max_roll_deg=0.0,
        max_pitch_deg=0.0,
        body_contacts=-1,
        stopped=False,
        fell_after=True,
        max_tilt_after_deg=None,
        resume_s=None,
        resumed=False,
        ok=False,
        dropped={},
        error=error,
    )


def engagement_ticks(base_tick: int, period_s: float, hz: int, phases: int) -> list[int]:
    """``phases`` ticks spread evenly over one period from ``base_tick`` (rounded, distinct)."""
    ticks = [base_tick + round(i * period_s * hz / phases) for i in range(phases)]
    if len(set(ticks)) != len(ticks):
        raise ValueError(
            f"{phases} phases do not fit in one period of {round(period_s * hz)} ticks"
        )
    return ticks


def run_estop(
    protocol: EStopProtocol,
    *,
    n_jobs: int = 1,
    on_trial: Callable[[Trial], None] = lambda t: None,
) -> Result:
    """Run every trial of ``protocol`` (at most ``n_jobs`` forked trials at a time)."""
    spec = EpisodeSpec(
        protocol.scenario,
        controller=protocol.controller,
        overrides=protocol.overrides,
        configs_dir=protocol.configs_dir,
    )
    cfg = spec.load()
    hz = cfg.rates.control_hz
    gait = cfg.gait.gaits.get(cfg.scenario.gait)
    if gait is None:
        raise ValueError(f"scenario {protocol.scenario!r} does not walk (gait {cfg.scenario.gait})")
    period_s = 1.0 / gait.frequency_hz
    stand_h = load_robot_params(cfg.path(cfg.robot_model)).stand.base_height_m
    chain = Chain(cfg, protocol.controller)
    results: dict[int, Trial] = {}
    running: dict[int, tuple[int, Path]] = {}
    t_hist: list[float] = []
    v_hist: list[float] = []
    try:
        with tempfile.TemporaryDirectory(prefix="tw_estop_") as tmp:

            def reap() -> None:
                pid, _ = os.waitpid(-1, 0)
                index, path = running.pop(pid)
                try:
                    trial = msgspec.json.decode(path.read_bytes(), type=Trial)
                except (OSError, msgspec.DecodeError) as err:
                    trial = _failed(index, f"child died: {err}")
                results[index] = trial
                on_trial(trial)

            def step(s: RobotState) -> RobotState:
                s = chain.step(s)
                t_hist.append(s.t_s)
                v_hist.append(forward_speed(s))
                return s

            state = chain.state
            while state.t_s < protocol.settle_s - 1e-9:
                state = step(state)
            last = _phase(chain)
            for _ in range(2 * round(period_s * hz)):  # to the front-left leg's cycle boundary
                state = step(state)
                if _phase(chain) < last:
                    break
                last = _phase(chain)
            else:
                raise ValueError(f"the gait of {protocol.scenario!r} is not stepping")
            ticks = engagement_ticks(state.tick, period_s, hz, protocol.phases)
            for index, tick in enumerate(ticks):
                while state.tick < tick:
                    state = step(state)
                t_arr, v_arr = np.asarray(t_hist), np.asarray(v_hist)
                recent = t_arr > state.t_s - protocol.window_s + 1e-9
                reference = float(v_arr[recent].mean())
                while len(running) >= max(n_jobs, 1):
                    reap()
                path = Path(tmp) / f"{index}.json"

                def run(index: int = index, reference: float = reference) -> Trial:
                    return _trial(
                        chain,
                        index=index,
                        reference_m_s=reference,
                        cfg=cfg,
                        protocol=protocol,
                        stand_height_m=stand_h,
                    )

                running[_fork(run, index, path)] = (index, path)
            while running:
                reap()
    finally:
        chain.close()
    trials = [results[i] for i in range(len(results))]
    sim_safety = msgspec.to_builtins(cfg.sim.safety)
    return Result(
        scenario=protocol.scenario,
        controller=protocol.controller,
        command_m_s=cfg.scenario.cmd_vel[0],
        stand_height_m=stand_h,
        estop={k: v for k, v in sim_safety.items() if k.startswith("estop")},
        protocol={k: v for k, v in dataclasses.asdict(protocol).items() if k != "configs_dir"},
        trials=trials,
        passed=sum(t.ok for t in trials),
    )


def _yes(flag: bool) -> str:
    return "yes" if flag else "NO"


def table_lines(result: Result) -> list[str]:
    """The trial table and the summary line."""
    head = (
        f"{'#':>2} {'phase':>5} {'t_on':>6} {'min h':>6} {'h rel':>6} {'|roll|':>6} "
        f"{'|pitch|':>7} {'body':>4} {'stopped':>7} {'resume':>6} {'tilt after':>10} {'ok':>3}"
    )
    units = (
        f"{'':>2} {'':>5} {'[s]':>6} {'[m]':>6} {'[m]':>6} {'[°]':>6} {'[°]':>7} {'':>4} "
        f"{'':>7} {'[s]':>6} {'[°]':>10} {'':>3}"
    )
    lines = [head, units]
    for t in result.trials:
        if t.error is not None:
            lines.append(f"{t.index:>2} error: {t.error}")
            continue
        resume = f"{t.resume_s:.2f}" if t.resume_s is not None else "-"
        after = f"{t.max_tilt_after_deg:.1f}" if t.max_tilt_after_deg is not None else "-"
        lines.append(
            f"{t.index:>2} {t.phase:>5.2f} {t.engage_s:>6.3f} {t.min_height_m:>6.3f} "
            f"{t.release_height_m:>6.3f} {t.max_roll_deg:>6.1f} {t.max_pitch_deg:>7.1f} "
            f"{t.body_contacts:>4} {_yes(t.stopped):>7} {resume:>6} "
            f"{after:>10} {_yes(t.ok):>3}"
        )
    p, e = result.protocol, result.estop
    refs = [t.reference_m_s for t in result.trials if t.error is None]
    lines.append(
        f"{result.passed} of {len(result.trials)}: stopped on its legs (min h > "
        f"{p['min_height_fraction']} x {result.stand_height_m:.2f} m, no body contact, "
        f"|roll|, |pitch| < {p['max_tilt_deg']}°) and walked again (forward speed "
        f"{p['resume_fraction']} x the trot's own "
        f"{np.mean(refs) if refs else math.nan:.3f} m/s at {result.command_m_s} m/s commanded, "
        f"within {p['resume_limit_s']} s of the release). {result.controller}, "
        f"{result.scenario}, hold {p['hold_s']} s; e-stop pose {e['estop_pose']}, crouch "
        f"{e['estop_crouch_m']} m, ramp {e['estop_ramp_s']} s"
    )
    return lines
