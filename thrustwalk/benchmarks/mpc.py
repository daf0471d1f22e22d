"""``mpc_solve_us``: the thrust MPC in a closed loop, timed, and checked against an exact solve.

The loop: :class:`services.mpc.plant.AttitudePlant` (free-body attitude, rotor-speed lag) with the
robot's real M = I⁻¹ B_τ, recomputed every step from joint angles that swing like a 1.5 Hz gait,
so the Hessian changes on every solve as it does in the service. A roll disturbance (a steady
-10 rad/s² plus a 12 rad/s² sine, and smaller pitch/yaw terms) keeps one side's props at zero
and drives the other side's into f_max at times, so both bounds become active. The MPC is told
80 % of the disturbance as its residual (a CRD that is roughly right).

The loop runs once untimed for the checks, then three times timed (it is deterministic, so
each solve is timed three times): the live percentiles of the first timed run are
``mpc_solve_us_*``; the per-solve minimum over the timed runs (``solve_us_min_of_runs``)
filters out other processes sharing the 2 cores. Every solve of the checked run is compared
with a reference for the SAME problem, built independently the textbook
way (``services.mpc.condense``) and solved to machine precision (OSQP at 1e-10, then the active
set is fixed and the reduced KKT system solved exactly). Reported per horizon: p50/p99 of the
backend call (update + solve), of the whole MPC step (q, P and solve), iterations, how often a
bound was active, and the max |f - f_ref| over every thrust of every solve, relative to f_max.
``h20_unblocked`` is the same loop with a free command every step (80 variables).

``mpc_h20_<backend>`` is the H=20 case for each OTHER backend, measured in the same process
with its runs interleaved with the configured backend's (run 1 of each, then run 2 of each, ...)
so that all of them share the machine's load; ``mpc_h20_backends`` sums up p50/p99 and the error
of every backend side by side, with the ratio to the configured one.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass, field
from typing import Any, get_args, get_type_hints

import msgspec
import numpy as np
import numpy.typing as npt
import osqp
import scipy.sparse as sp

from services.mpc.condense import DenseQp, condense
from services.mpc.controller import RobotThrustModel, ThrustMpc
from services.mpc.plant import AttitudePlant
from services.mpc.service import resolve_from_checkpoint
from shared.config import load_stack
from shared.config.mpc import MpcConfig, MpcSolverConfig
from shared.config.robot import load_robot_params
from shared.robot import RobotModel
from shared.stats import percentiles_us

FloatArray = npt.NDArray[np.float64]
WARMUP = 20
BACKENDS: tuple[str, ...] = get_args(get_type_hints(MpcSolverConfig)["backend"])  # all of them


def exact_box_qp(qp: DenseQp, upper: float) -> FloatArray:
    """min ½vᵀPv + qᵀv on [0, upper]ⁿ to machine precision (OSQP 1e-10, then exact active set)."""
    n = qp.q.size
    solver = osqp.OSQP()
    p = sp.csc_matrix(np.triu(qp.p))
    solver.setup(
        P=p, q=qp.q, A=sp.identity(n, format="csc"), l=np.zeros(n), u=np.full(n, upper),
        verbose=False, polishing=False, eps_abs=1e-10, eps_rel=1e-10, max_iter=200_000,
        check_termination=1,
    )  # fmt: skip
    v = np.clip(solver.solve(raise_error=False).x, 0.0, upper)
    for _ in range(5):  # fix the active set, solve the free variables exactly, repeat if needed
        grad = qp.p @ v + qp.q
        at_lo = (v <= 1e-7 * upper) & (grad >= 0.0)
        at_hi = (v >= upper * (1 - 1e-7)) & (grad <= 0.0)
        free = ~(at_lo | at_hi)
        fixed = np.where(at_hi, upper, 0.0)
        rhs = -(qp.q[free] + qp.p[np.ix_(free, ~free)] @ fixed[~free])
        cand = fixed.copy()
        cand[free] = np.linalg.solve(qp.p[np.ix_(free, free)], rhs)
        if np.all(cand >= -1e-12) and np.all(cand <= upper * (1 + 1e-12)):
            return np.asarray(np.clip(cand, 0.0, upper))
        v = np.clip(cand, 0.0, upper)
    return np.asarray(v)


def _gait_joints(q_stand: FloatArray, t_s: float) -> FloatArray:
    """Stand angles plus a 1.5 Hz swing of every joint, trot-like phases per leg."""
    q = q_stand.copy()
    phase = 2.0 * math.pi * 1.5 * t_s + np.array([0.0, math.pi, math.pi, 0.0])
    q[0::3] += 0.08 * np.sin(phase)
    q[1::3] += 0.25 * np.sin(phase)
    q[2::3] += 0.35 * np.sin(phase + 0.5)
    return q


@dataclass
class LoopRun:
    """One closed-loop run: per-solve times [s] (after warm-up) and what the solves did."""

    solve_s: list[float] = field(default_factory=list)
    step_s: list[float] = field(default_factory=list)
    iterations: list[int] = field(default_factory=list)
    active: list[bool] = field(default_factory=list)
    errors_n: list[float] = field(default_factory=list)
    failures: int = 0
    final_roll_rad: float = 0.0
    f_max_n: float = 1.0


def closed_loop(mpc_cfg: MpcConfig, steps: int, reference: bool = True) -> LoopRun:
    """Run the loop for ``steps`` MPC periods (deterministic: the same sequence every run)."""
    stack = load_stack()
    params = load_robot_params(stack.path(stack.robot_model))
    th = params.thruster
    robot = RobotModel.load(params.urdf_path(stack.path("")))
    thrust_model = RobotThrustModel(robot, th, mpc_cfg.model.rotor_drag)
    q_stand = np.asarray(params.stand.joint_angles_rad, dtype=np.float64)
    m0 = thrust_model.acc_per_thrust(q_stand)
    mpc = ThrustMpc(mpc_cfg, th.f_max_n, th.c_f_n_s2_per_rad2, th.time_constant_s, m0)
    plant = AttitudePlant(m0, th.c_f_n_s2_per_rad2, th.time_constant_s)
    dt = mpc_cfg.dt_s
    run = LoopRun(f_max_n=mpc.f_max_n)
    v_y = 0.0  # body-y velocity [m/s]: the free-body drift of the thrust the loop applies
    for k in range(steps):
        t = k * dt
        q = _gait_joints(q_stand, t)
        m = thrust_model.acc_per_thrust(q)
        lateral = thrust_model.lateral_acc_per_thrust(q)
        plant.m = m
        dist = np.array(
            [-10.0 + 12.0 * math.sin(2 * math.pi * 1.3 * t), 3.0 * math.sin(5 * t), 2.0]
        )
        out = mpc.solve(
            plant.theta,
            plant.omega,
            plant.thrust_n,
            m,
            0.8 * dist,
            lateral_acc_per_thrust=lateral,
            lateral_vel_m_s=v_y,
        )
        plant.step(out.thrust_n, dt, dist)
        v_y += dt * float(lateral @ plant.thrust_n)
        if not out.ok:
            run.failures += 1
        if k < WARMUP:
            continue
        run.solve_s.append(out.solve_us * 1e-6)
        run.step_s.append(out.step_us * 1e-6)
        run.iterations.append(out.iterations)
        v = mpc.last_solution
        run.active.append(bool(np.any(v <= 1e-6) or np.any(v >= mpc.f_max_n - 1e-6)))
        if reference and out.ok and mpc.last_inputs is not None:
            v_ref = exact_box_qp(condense(mpc.model, mpc.last_inputs), mpc.f_max_n)
            run.errors_n.append(float(np.abs(v - v_ref).max()))
    run.final_roll_rad = float(plant.theta[0])
    return run


def measure(mpc_cfg: MpcConfig, steps: int, repeats: int = 3) -> dict[str, Any]:
    """The loop ``repeats`` times: live percentiles of the first run, per-solve minimum over
    the runs (the same deterministic sequence, so each solve is timed ``repeats`` times and
    another process's interference is filtered out), and the first run's checks."""
    return measure_interleaved([mpc_cfg], steps, repeats)[0]


def measure_interleaved(
    mpc_cfgs: list[MpcConfig], steps: int, repeats: int = 3
) -> list[dict[str, Any]]:
    """``measure`` for several configurations, their runs interleaved (run i of each config
    before run i + 1 of any), so a load that comes and goes hits all of them alike."""
    runs: list[list[LoopRun]] = [[] for _ in mpc_cfgs]
    for i in range(repeats + 1):  # run 0 checks against the reference and is not timed
        for cfg, cfg_runs in zip(mpc_cfgs, runs, strict=True):
            cfg_runs.append(closed_loop(cfg, steps, reference=(i == 0)))
    return [_summary(r[0], r[1:]) for r in runs]


def _summary(checked: LoopRun, timed: list[LoopRun]) -> dict[str, Any]:
    """The ``measure`` dict of one configuration: checks from the reference run ``checked``
    (its reference solves between the timed ones would pollute the caches), times from
    ``timed``, the same deterministic loop."""
    n = min(len(r.solve_s) for r in timed)
    best_solve = np.min([r.solve_s[:n] for r in timed], axis=0)
    best_step = np.min([r.step_s[:n] for r in timed], axis=0)
    return {
        "solve_us": percentiles_us(timed[0].solve_s),
        "solve_us_min_of_runs": percentiles_us(best_solve),
        "step_us": percentiles_us(timed[0].step_s),
        "step_us_min_of_runs": percentiles_us(best_step),
        "runs": len(timed),
        "iterations_p50": float(np.median(checked.iterations)) if checked.iterations else 0.0,
        "iterations_max": int(max(checked.iterations, default=0)),
        "bound_active_fraction": round(float(np.mean(checked.active)), 3)
        if checked.active
        else 0.0,
        "max_error_rel_fmax": float(max(checked.errors_n, default=0.0)) / checked.f_max_n,
        "failures": checked.failures,
        "final_roll_rad": round(checked.final_roll_rad, 5),
    }


def bench_mpc(args: argparse.Namespace) -> dict[str, Any]:
    """``mpc_solve_us`` (and step, iterations, error) for H=10 and H=20, configured settings,
    plus H=20 without move blocking (80 variables) for comparison."""
    base = resolve_from_checkpoint(load_stack()).mpc  # the settings the service runs with
    out: dict[str, Any] = {}
    steps = max(200, min(int(args.n), 3000))
    cases: list[tuple[str, int, tuple[int, ...] | None]] = [
        ("h10", 10, _scaled_blocks(base.input_blocks, base.horizon_steps, 10)),
        ("h20", 20, _scaled_blocks(base.input_blocks, base.horizon_steps, 20)),
        ("h20_unblocked", 20, None),
    ]
    others = [b for b in BACKENDS if b != base.solver.backend]
    for name, h, blocks in cases:
        cfg = msgspec.structs.replace(base, horizon_steps=h, input_blocks=blocks)
        cfgs = [cfg]
        if name == "h20":  # every other backend side by side, in the same interleaved runs
            cfgs += [
                msgspec.structs.replace(cfg, solver=msgspec.structs.replace(cfg.solver, backend=b))
                for b in others
            ]
        results = measure_interleaved(cfgs, steps if blocks is not None else steps // 2)
        res = results[0]
        out[f"mpc_solve_us_{name}"] = res.pop("solve_us")
        out[f"mpc_step_us_{name}"] = res.pop("step_us")
        out[f"mpc_{name}"] = {"backend": cfg.solver.backend, "blocks": list(blocks or []), **res}
        if name == "h20":
            out.update(
                _side_by_side(cfg.solver.backend, out, dict(zip(others, results[1:], strict=True)))
            )
    return out


def _side_by_side(
    configured: str, out: dict[str, Any], others: dict[str, dict[str, Any]]
) -> dict[str, Any]:
    """``mpc_h20_<backend>`` per other backend and the ``mpc_h20_backends`` comparison."""
    rows = {configured: {"solve_us": out["mpc_solve_us_h20"], **out["mpc_h20"]}}
    entries: dict[str, Any] = {}
    for backend, res in others.items():
        entries[f"mpc_h20_{backend}"] = {"backend": backend, **res}
        rows[backend] = res
    ref = rows[configured]

    def ratio(a: float, b: float) -> float | None:
        return round(a / b, 3) if b > 0 else None

    entries["mpc_h20_backends"] = {
        backend: {
            "solve_us_p50": r["solve_us"]["p50"],
            "solve_us_p99": r["solve_us"]["p99"],
            "min_of_runs_p50": r["solve_us_min_of_runs"]["p50"],
            "min_of_runs_p99": r["solve_us_min_of_runs"]["p99"],
            "p50_ratio_to_configured": ratio(r["solve_us"]["p50"], ref["solve_us"]["p50"]),
            "min_of_runs_p50_ratio_to_configured": ratio(
                r["solve_us_min_of_runs"]["p50"], ref["solve_us_min_of_runs"]["p50"]
            ),
            "max_error_rel_fmax": r["max_error_rel_fmax"],
            "failures": r["failures"],
            "iterations_p50": r["iterations_p50"],
        }
        for backend, r in rows.items()
    }
    return entries


def _scaled_blocks(blocks: tuple[int, ...] | None, h_cfg: int, h: int) -> tuple[int, ...] | None:
    """The configured move blocks for ``h_cfg`` steps, truncated or extended to ``h`` steps."""
    if blocks is None:
        return None
    out: list[int] = []
    for b in blocks:
        if sum(out) + b > h:
            break
        out.append(b)
    if sum(out) < h:
        out.append(h - sum(out))
    return tuple(out) if h != h_cfg else blocks


#: Steps of ``closed_loop`` while the robot is upright: its free-body sideways velocity has no
#: damping, and at H=20 with the configured settings the roll stays near zero for 500 steps
#: (-0.05 rad) but has run away by 1000 (-68 rad; every solve on a bound from then on).
UPRIGHT_STEPS = 500


def bench_mpc_step_h20(args: argparse.Namespace) -> dict[str, Any]:
    """``mpc_step_us_h20`` alone: the H=20 case of ``bench_mpc`` with the configured backend
    and blocks (the whole MPC step: q, P and the solve), checked against the exact solve, over
    the upright part of the loop (``UPRIGHT_STEPS``; ``final_roll_rad`` says it stayed so)."""
    base = resolve_from_checkpoint(load_stack()).mpc
    steps = max(200, min(int(args.n), UPRIGHT_STEPS))
    blocks = _scaled_blocks(base.input_blocks, base.horizon_steps, 20)
    cfg = msgspec.structs.replace(base, horizon_steps=20, input_blocks=blocks)
    res = measure(cfg, steps)
    return {
        "mpc_step_us_h20": {**res.pop("step_us"), "n": steps - WARMUP},
        "mpc_solve_us_h20": res.pop("solve_us"),
        "mpc_h20": {"backend": cfg.solver.backend, "blocks": list(blocks or []), **res},
    }
