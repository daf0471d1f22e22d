"""Fore-aft tumbles: does M know what the props can do there, and how far over is the robot
when a prop sits at its limit? (findings.md, session 22, D3.)

Reruns push trials of a validation protocol in process (``thrustwalk.experiments.inproc.Chain``,
the sweep's chain) from the onset. Every ``--every`` control ticks for ``--probe-s`` it
measures each prop's true angular authority with ``thrust_authority.probe`` (one forked child
per prop, ``--delta`` N more thrust, the tick's commands held for ``--window`` ticks) and sets
the roll row against three models of it: support on every foot (both MPCs' M), support on the
sim's contacts, and the free body. Over ``--after-s`` it keeps every tick's thrust, tilt and
body-y velocity. Prints the median |true - model| by the feet down in the sim, the roll
authority of the prop with the most thrust at the ticks where it is at ``--limit-n`` or more,
and the tilt at those ticks against the rest.

    .venv/bin/python scripts/push_tumble.py --controller nominal --onset-s 2.0095 --phases 60 \\
        23.75:+x:12 28.75:-x:0

Arguments: FORCE:DIRECTION:SEED per trial (the protocol's onset for that seed).
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass, field
from typing import cast

import msgspec
import numpy as np
import numpy.typing as npt
from thrust_authority import probe

from services.mpc.controller import RobotThrustModel
from shared.config.stack import CONFIGS_DIR
from shared.features import world_to_body
from thrustwalk.experiments.common import gait_period_s
from thrustwalk.experiments.grid import trial
from thrustwalk.experiments.inproc import Chain
from thrustwalk.experiments.protocol import Controller, Direction, PushProtocol, load_protocol

FloatArray = npt.NDArray[np.float64]
FALL_TILT_RAD = 1.0  # early stop, as scripts/push_counterfactual.py (the sweep: thrustwalk.metrics)
MODELS = ("every foot", "sim's contacts", "free body")


@dataclass
class Record:
    """Probes (true and modelled roll rows, feet down) and per-tick states of some trials."""

    true: list[FloatArray] = field(default_factory=list)  # (4,) roll row [rad/s² per N]
    model: list[FloatArray] = field(default_factory=list)  # (3 models, 4)
    feet: list[int] = field(default_factory=list)
    probe_thrust: list[FloatArray] = field(default_factory=list)
    ticks: list[FloatArray] = field(default_factory=list)  # thrust (4), roll, pitch, v_y


def run_trial(
    case: str, protocol: PushProtocol, period_s: float, args: argparse.Namespace, out: Record
) -> bool:
    """Rerun one FORCE:DIRECTION:SEED trial into ``out``; True if it tipped past FALL_TILT_RAD within --after-s."""
    force, direction, seed = case.split(":")
    tr = trial(
        protocol,
        controller=cast(Controller, args.controller),
        force_n=float(force),
        direction=cast(Direction, direction),
        seed=int(seed),
        gait_period_s=period_s,
    )
    chain = Chain(tr.spec("push").load(), "crd")  # the CRD core runs either way, as in probe
    assert chain.mpc is not None
    support = chain.mpc.thrust_models["nominal"]
    free = RobotThrustModel(support.robot, chain.plant.params.thruster, True, "com")
    state = chain.state
    try:
        while state.t_s < tr.onset_s + args.after_s:
            probing = state.t_s < tr.onset_s + args.probe_s
            if state.t_s >= tr.onset_s and probing and state.tick % args.every == 0:
                q = np.asarray(state.joint_pos_rad, dtype=np.float64)
                out.true.append(probe(chain, state, args.delta, args.window)[0])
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


def report(rec: Record, limit_n: float) -> None:
    """The three tables of the module docstring."""
    true, model, feet = np.array(rec.true), np.array(rec.model), np.array(rec.feet)
    print(f"{len(true)} probes; median |true - model| of the roll row [rad/s² per N]")
    print(f"{'feet down':>9} {'probes':>6} " + " ".join(f"{m:>14}" for m in MODELS) + "  |true|")
    for k in range(5):
        sel = feet == k
        if sel.any():
            errs = [np.median(np.abs(true[sel] - model[sel, j])) for j in range(len(MODELS))]
            cells = " ".join(f"{e:>14.3f}" for e in errs)
            print(f"{k:>9} {sel.sum():>6} {cells}  {np.median(np.abs(true[sel])):.3f}")
    thrust = np.array(rec.probe_thrust)
    sat = thrust.max(axis=1) >= limit_n
    top = thrust.argmax(axis=1)[sat]
    rows = np.flatnonzero(sat)
    medians = [f"{m} {np.median(model[rows, j, top]):+.3f}" for j, m in enumerate(MODELS)]
    print(f"the prop with the most thrust, at >= {limit_n:g} N ({sat.sum()} probes): median roll")
    print(f"  true {np.median(true[rows, top]):+.3f}, " + ", ".join(medians))
    ticks = np.array(rec.ticks)
    at_limit = ticks[:, :4].max(axis=1) >= limit_n
    for name, sel in (("a prop at its limit", at_limit), ("the other ticks", ~at_limit)):
        roll, pitch, v_y = (np.median(np.abs(ticks[sel, 4 + i])) for i in range(3))
        print(
            f"{name:>20}: {sel.sum():6d} ticks, median |roll| {math.degrees(roll):.1f} deg, "
            f"|pitch| {math.degrees(pitch):.1f} deg, |v_y| {v_y:.2f} m/s"
        )


def main() -> None:
    """Parse the arguments, run the trials, print the tables."""
    ap = argparse.ArgumentParser(description=(__doc__ or "").split("\n")[0])
    ap.add_argument("cases", nargs="+", metavar="FORCE:DIRECTION:SEED")
    ap.add_argument("--controller", default="nominal", choices=["nominal", "crd"])
    ap.add_argument("--onset-s", type=float, default=2.0095)
    ap.add_argument("--phases", type=int, default=60)
    ap.add_argument("--every", type=int, default=10, help="probe period [control ticks]")
    ap.add_argument("--window", type=int, default=50, help="open-loop window [control ticks]")
    ap.add_argument("--delta", type=float, default=4.0, help="thrust step [N]")
    ap.add_argument("--probe-s", type=float, default=1.0, help="probe this long after the onset")
    ap.add_argument("--after-s", type=float, default=1.5, help="run this long after the onset")
    ap.add_argument("--limit-n", type=float, default=28.0, help="a prop 'at its limit' [N]")
    args = ap.parse_args()
    protocol = msgspec.structs.replace(
        load_protocol(PushProtocol, "push"), onset_s=args.onset_s, phases=args.phases
    )
    period_s = gait_period_s(protocol.scenario, (), CONFIGS_DIR)
    rec = Record()
    for case in args.cases:
        fell = run_trial(case, protocol, period_s, args, rec)
        print(case, "fell" if fell else "stood", flush=True)
    report(rec, args.limit_n)


if __name__ == "__main__":
    main()
