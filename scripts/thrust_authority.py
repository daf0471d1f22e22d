"""Is the learned thrust Jacobian right? Each prop's true angular authority, measured in the sim.

The CRD MPC models ω̇ ≈ (M + J) f + c: M the nominal (support) model, J the network's
d(residual)/d(thrust). J is never trained as a derivative, only through the values. This
measures the derivative directly: at every probe tick of a lockstep in-process episode the
process forks one child per prop; the child raises that prop's thrust by ``--delta`` N (its rotor
speed, so the motor lag then acts as usual), runs the same commands for one control tick and
reports ω̇. The parent's own tick is the baseline, so the true authority of prop i is
Δω̇ / Δf̄ (f̄: the trapezoid of the applied thrust over the tick). Against it: M (what nominal
uses) and M + J (what the CRD MPC uses, before its trust weight and low-pass on J).

    .venv/bin/python scripts/thrust_authority.py --scenario trot --controller crd \\
        --from 1.0 --to 4.0 --out /tmp/ta_trot.npz
    .venv/bin/python scripts/thrust_authority.py --scenario trot --controller crd \\
        --push=30,-y,2.2 --from 2.2 --to 2.7

Prints, per axis and prop, the median true authority against M's and M + J's, for the prop's
leg in stance and in swing (the state's contact flags), with each model's RMS error; saves
every probe with ``--out``. One tick (2 ms) is linear in ``--delta`` but shows the legs'
compliance; over the MPC's step (``--ticks 5``) a small step moves touchdowns, so use ~4 N.
"""

from __future__ import annotations

import argparse
import os
import pickle
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from shared.layout import N_PROPS
from shared.messages import RobotState
from thrustwalk.episode import EpisodeSpec
from thrustwalk.experiments.grid import PushTrial
from thrustwalk.experiments.inproc import Chain

FloatArray = npt.NDArray[np.float64]


def _probe_child(
    chain: Chain, state: RobotState, prop: int | None, *, delta_n: float, ticks: int, w: int
) -> None:
    """In a forked child: raise ``prop``'s thrust by ``delta_n`` (None: the baseline), apply
    tick k's commands for ``ticks`` ticks (open loop), report ω̇ and thrust per tick, exit."""
    bank = chain.plant.thrusters
    if prop is not None:
        speed = bank.speed_rad_s.copy()
        speed[prop] = np.sqrt((bank.thrust_n()[prop] + delta_n) / bank.c_f)
        bank.set_speed(speed)
    f_start = bank.thrust_n().copy()
    acc, thrust = [], []
    nxt = chain.step(state)
    sel = chain.inbox.select(state.tick)
    for _ in range(ticks):
        acc.append(np.asarray(nxt.base_ang_acc_rad_s2))
        thrust.append(np.asarray(nxt.thrust_n))
        if len(acc) < ticks:
            nxt = chain.plant.step(sel.joint_target_rad, sel.prop_speed_rad_s)
    os.write(w, pickle.dumps((np.asarray(acc), np.vstack([f_start, *thrust]))))
    os._exit(0)


def probe(chain: Chain, state: RobotState, delta_n: float, ticks: int) -> FloatArray:
    """True authority (3, 4) [rad/s² per N] over ``ticks`` open-loop ticks from ``state``:
    mean Δω̇ over mean Δf (trapezoid) of each prop's child against the baseline child."""
    children = []
    for prop in (None, *range(N_PROPS)):
        r, w = os.pipe()
        pid = os.fork()
        if pid == 0:
            os.close(r)
            _probe_child(chain, state, prop, delta_n=delta_n, ticks=ticks, w=w)
        os.close(w)
        children.append((pid, r))
    reports = []
    for pid, r in children:
        with os.fdopen(r, "rb") as f:
            reports.append(pickle.loads(f.read()))
        os.waitpid(pid, 0)
    (acc0, f0), *perturbed = reports
    auth = np.zeros((3, N_PROPS))
    for i, (acc, f) in enumerate(perturbed):
        df = f[:, i] - f0[:, i]
        auth[:, i] = (acc - acc0).mean(0) / (0.5 * (df[:-1] + df[1:])).mean()
    return auth


def main() -> None:
    """Run the episode, probing every ``--every`` ticks in [--from, --to]."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenario", default="trot")
    ap.add_argument("--controller", default="crd", choices=["nominal", "crd"])
    ap.add_argument("--push", metavar="FORCE_N,DIR,ONSET_S", help="e.g. 30,-y,2.2 (0.5 s long)")
    ap.add_argument("--from", dest="t0", type=float, default=1.0)
    ap.add_argument("--to", dest="t1", type=float, default=4.0)
    ap.add_argument("--every", type=int, default=5, help="probe period [control ticks]")
    ap.add_argument("--delta", type=float, default=1.0, help="thrust step [N]")
    ap.add_argument("--ticks", type=int, default=5, help="open-loop window [control ticks]")
    ap.add_argument("--set", action="append", default=[], help="config override")
    ap.add_argument("--out", type=Path)
    args = ap.parse_args()
    extra = tuple(args.set)
    if args.push:
        force, direction, onset = args.push.split(",")
        push = PushTrial(args.controller, float(force), direction, 0, float(onset), 0.5, 1.0)
        extra = (*push.overrides(), *extra)
    spec = EpisodeSpec(
        scenario=args.scenario, controller=args.controller, overrides=extra, duration_s=args.t1
    )
    cfg = spec.load()
    chain = Chain(cfg, "crd")  # the CRD core runs for J either way; the MPC mode is the spec's
    mpc = chain.mpc
    assert mpc is not None and chain.crd is not None
    hz = cfg.rates.control_hz
    rows: dict[str, list[FloatArray]] = {k: [] for k in ("t", "true", "m", "j", "contact", "rpy")}
    state = chain.state
    while state.tick < round(args.t1 * hz):
        if state.tick >= round(args.t0 * hz) and state.tick % args.every == 0:
            pred = chain.crd.predict(state)
            m = mpc.acc_per_thrust(state, "nominal")
            auth = probe(chain, state, args.delta, args.ticks)
            rows["t"].append(np.asarray(state.t_s))
            rows["true"].append(auth)
            rows["m"].append(m)
            rows["j"].append(np.reshape(pred.residual_thrust_jacobian, (3, N_PROPS)))
            rows["contact"].append(np.asarray(state.foot_contact, dtype=bool))
            rows["rpy"].append(np.asarray(state.base_rpy_rad))
        state = chain.step(state)
    chain.close()
    data = {k: np.asarray(v) for k, v in rows.items()}
    report(data)
    if args.out:
        np.savez(args.out, **data)  # type: ignore[arg-type]


def report(d: dict[str, npt.NDArray[Any]]) -> None:
    """Per axis, per prop, for its leg in stance and in swing: the median true authority,
    M's and M + J's, and the RMS error of M and of M + J."""
    print(f"{len(d['t'])} probes, t {d['t'][0]:.3f}-{d['t'][-1]:.3f} s [rad/s² per N]")
    print("axis  leg     per prop FL FR RL RR: median true / M / M+J;  RMS error M, M+J")
    for axis, name in enumerate(("roll", "pitch", "yaw")):
        for in_contact, phase in ((True, "stance"), (False, "swing")):
            cells, err_m, err_mj = [], [], []
            for i in range(N_PROPS):
                rows = d["contact"][:, i] == in_contact
                true, m = d["true"][rows, axis, i], d["m"][rows, axis, i]
                mj = m + d["j"][rows, axis, i]
                cells.append(f"{np.median(true):+.2f}/{np.median(m):+.2f}/{np.median(mj):+.2f}")
                err_m.append(m - true)
                err_mj.append(mj - true)
            rms = [float(np.sqrt(np.mean(np.concatenate(e) ** 2))) for e in (err_m, err_mj)]
            print(f"{name:5s} {phase:6s}  {'  '.join(cells)};  {rms[0]:.3f}, {rms[1]:.3f}")


if __name__ == "__main__":
    main()
