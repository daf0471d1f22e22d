"""Each prop's true angular authority at one state of an in-process chain, measured in the sim.

Both MPCs model the body's angular acceleration as ω̇ ≈ M f + c, M the thrust model (3, 4)
[rad/s² per N]; the CRD MPC adds the network's J = ∂ω̇_res/∂f. Neither M nor J is measured
against the plant by anything else, so this measures the derivative directly. At a state of
a :class:`~thrustwalk.experiments.inproc.Chain` the process forks one child per prop and one
baseline child; a child raises its prop's thrust by ``delta_n`` (through the rotor speed, so
the motor lag then acts as usual), answers the state as the chain does, holds those commands
open loop for ``ticks`` ticks and reports ω̇ and the applied thrust per tick. Prop i's
authority is the mean Δω̇ over the mean Δf̄ against the baseline (f̄: the trapezoid of the
applied thrust over each tick). The parent's chain is untouched. One tick (2 ms) is linear in
``delta_n`` but shows the legs' compliance; over many ticks a large step moves touchdowns, so
~4 N suits a 100 ms window.
"""

from __future__ import annotations

import os
import pickle

import numpy as np
import numpy.typing as npt

from shared.layout import N_PROPS
from shared.messages import RobotState
from thrustwalk.experiments.inproc import Chain

FloatArray = npt.NDArray[np.float64]


def _probe_child(
    chain: Chain, state: RobotState, prop: int | None, *, delta_n: float, ticks: int, w: int
) -> None:
    """In a forked child: raise ``prop``'s thrust by ``delta_n`` (None: the baseline), apply
    the state's commands for ``ticks`` ticks (open loop), write ω̇ and thrust per tick, exit."""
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
    """True authority (3, 4) [rad/s² per N] of every prop over ``ticks`` open-loop ticks from
    ``state`` (the chain's current state): mean Δω̇ over mean Δf̄ of each prop's child
    against the baseline child."""
    children = []
    for prop in (None, *range(N_PROPS)):
        r, w = os.pipe()
        pid = os.fork()
        if pid == 0:  # the child never returns: it writes its report and exits
            try:
                os.close(r)
                _probe_child(chain, state, prop, delta_n=delta_n, ticks=ticks, w=w)
            finally:
                os._exit(1)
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
