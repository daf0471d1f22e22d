"""Fore-aft tumbles: does the MPC's thrust model M know what the props can do there, and how far
over is the robot when a prop sits at its limit?

A fore-aft push that the MPCs fail to catch ends with the robot on one or two feet and a prop
at full thrust. Whether the support-point model (docs/decisions.md, sections 1 and 2) still
describes the props there is measured here: push trials of a protocol (``trial``: force,
direction, seed) are run in process (:class:`~thrustwalk.experiments.inproc.Chain`, the
sweep's chain) from the start. From the onset, every ``every`` ticks for ``probe_s`` it
measures each prop's true roll authority (:func:`thrustwalk.experiments.authority.probe`) and
sets it against three models of it: support under every foot (what both MPCs use), support
under the sim's contacts, and the free body. Over ``after_s`` after the onset it keeps every
tick's thrust, tilt and body-y velocity. :func:`report_lines` gives the median |true − model|
by the feet down in the sim, the roll authority of the prop with the most thrust at the
probes where it is at ``limit_n`` or more, and the tilt at the ticks a prop is there against
the others.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import numpy.typing as npt

from services.mpc.controller import RobotThrustModel
from shared.features import world_to_body
from shared.layout import N_LEGS, N_PROPS
from thrustwalk.experiments.authority import probe
from thrustwalk.experiments.common import gait_period_s
from thrustwalk.experiments.grid import DIRECTIONS, PushTrial, trial
from thrustwalk.experiments.inproc import Chain
from thrustwalk.experiments.protocol import Controller, Direction, PushProtocol

FloatArray = npt.NDArray[np.float64]
#: Early stop [rad] of a trial's run, short of the sweep's fall tilt (thrustwalk.metrics, 60°).
FALL_TILT_RAD = 1.0
MODELS = ("every foot", "sim's contacts", "free body")


@dataclass(frozen=True)
class Settings:
    """Probe period and window [ticks], thrust step [N], how long to probe and to run [s]."""

    every: int = 10
    window: int = 50
    delta_n: float = 4.0
    probe_s: float = 1.0
    after_s: float = 1.5


@dataclass
class Record:
    """Probes (true and modelled roll rows, feet down, thrust) and per-tick states of trials."""

    true: list[FloatArray] = field(default_factory=list)  # (4,) roll row [rad/s² per N]
    model: list[FloatArray] = field(default_factory=list)  # (3 models, 4)
    feet: list[int] = field(default_factory=list)
    probe_thrust: list[FloatArray] = field(default_factory=list)  # (4,) [N]
    ticks: list[FloatArray] = field(default_factory=list)  # thrust (4), roll, pitch, v_y


def parse_case(text: str) -> tuple[float, Direction, int]:
    """``FORCE:DIRECTION:SEED`` (e.g. ``23.75:+x:12``); ValueError when malformed."""
    parts = text.split(":")
    if len(parts) != 3 or parts[1] not in DIRECTIONS:
        raise ValueError(f"{text}: give FORCE:DIRECTION:SEED, DIRECTION one of {list(DIRECTIONS)}")
    return float(parts[0]), parts[1], int(parts[2])


def run_trial(tr: PushTrial, chain: Chain, s: Settings, out: Record) -> bool:
    """Run ``tr`` on ``chain`` (built for it, closed here) into ``out``; True if it tipped past
    FALL_TILT_RAD within ``after_s`` of the onset."""
    try:
        assert chain.mpc is not None
        support = chain.mpc.thrust_models["nominal"]
        free = RobotThrustModel(support.robot, chain.plant.params.thruster, True, "com")
        state = chain.state
        while state.t_s < tr.onset_s + s.after_s:
            probing = state.t_s < tr.onset_s + s.probe_s
            if state.t_s >= tr.onset_s and probing and state.tick % s.every == 0:
                q = np.asarray(state.joint_pos_rad, dtype=np.float64)
                out.true.append(probe(chain, state, s.delta_n, s.window)[0])
                models = [
                    support.acc_per_thrust(q, None),
                    support.acc_per_thrust(q, state.foot_contact),
                    free.acc_per_thrust(q, None),
                ]
                out.model.append(np.array([m[0] for m in models]))
                out.feet.append(sum(state.foot_contact or ()))
                out.probe_thrust.append(np.asarray(state.thrust_n, dtype=np.float64))
            state = chain.step(state)
            if state.t_s >= tr.onset_s:
                v_y = float(world_to_body(state, np.asarray(state.base_lin_vel_m_s))[1])
                roll, pitch = state.base_rpy_rad[0], state.base_rpy_rad[1]
                out.ticks.append(np.array([*state.thrust_n, roll, pitch, v_y]))
                if max(abs(roll), abs(pitch)) > FALL_TILT_RAD:
                    return True
    finally:
        chain.close()
    return False


def run_tumbles(
    cases: Sequence[str],
    protocol: PushProtocol,
    controller: Controller,
    s: Settings,
    *,
    overrides: tuple[str, ...] = (),
    configs_dir: Path,
    on_trial: Callable[[str, bool], None] = lambda case, fell: None,
) -> Record:
    """Every case of ``protocol`` with ``controller`` (``overrides``: the stack's ``--set``)."""
    period_s = gait_period_s(protocol.scenario, overrides, configs_dir)
    rec = Record()
    for case in cases:
        force, direction, seed = parse_case(case)
        tr = trial(
            protocol,
            controller=controller,
            force_n=force,
            direction=direction,
            seed=seed,
            gait_period_s=period_s,
        )
        cfg = tr.spec(protocol.scenario, overrides, configs_dir).load()
        chain = Chain(cfg, "crd")  # the CRD core runs either way; the MPC mode is the spec's
        on_trial(case, run_trial(tr, chain, s, rec))
    return rec


def _median(values: FloatArray) -> float:
    return float(np.median(values)) if values.size else math.nan


def report_lines(rec: Record, limit_n: float) -> list[str]:
    """The three tables of the module docstring (medians of nothing are ``nan``)."""
    n = len(rec.true)
    lines = [f"{n} probes; median |true - model| of the roll row [rad/s² per N]"]
    lines.append(
        f"{'feet down':>9} {'probes':>6} " + " ".join(f"{m:>14}" for m in MODELS) + "  |true|"
    )
    true = np.array(rec.true).reshape(n, N_PROPS)
    model = np.array(rec.model).reshape(n, len(MODELS), N_PROPS)
    feet = np.array(rec.feet, dtype=np.int64)
    for k in range(N_LEGS + 1):
        sel = feet == k
        if sel.any():
            errs = [_median(np.abs(true[sel] - model[sel, j])) for j in range(len(MODELS))]
            cells = " ".join(f"{e:>14.3f}" for e in errs)
            lines.append(f"{k:>9} {sel.sum():>6} {cells}  {_median(np.abs(true[sel])):.3f}")
    thrust = np.array(rec.probe_thrust).reshape(n, N_PROPS)
    sat = thrust.max(axis=1) >= limit_n
    top = thrust.argmax(axis=1)[sat]
    rows = np.flatnonzero(sat)
    medians = [f"{m} {_median(model[rows, j, top]):+.3f}" for j, m in enumerate(MODELS)]
    lines.append(
        f"the prop with the most thrust, at >= {limit_n:g} N ({sat.sum()} probes): median roll"
    )
    lines.append(f"  true {_median(true[rows, top]):+.3f}, " + ", ".join(medians))
    ticks = np.array(rec.ticks).reshape(len(rec.ticks), N_PROPS + 3)
    at_limit = ticks[:, :N_PROPS].max(axis=1) >= limit_n
    for name, sel in (("a prop at its limit", at_limit), ("the other ticks", ~at_limit)):
        roll, pitch, v_y = (_median(np.abs(ticks[sel, N_PROPS + i])) for i in range(3))
        lines.append(
            f"{name:>20}: {sel.sum():6d} ticks, median |roll| {math.degrees(roll):.1f} deg, "
            f"|pitch| {math.degrees(pitch):.1f} deg, |v_y| {v_y:.2f} m/s"
        )
    return lines
