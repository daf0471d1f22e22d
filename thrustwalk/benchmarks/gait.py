"""What the gait costs per control tick, in-process (no bus).

* ``gait_tick_us``: one whole tick of the gait service's core, ``GaitLoop.on_state``: reading a
  RobotState, the schedule, Raibert placement, swing curves, posture correction, the
  damped-least-squares IK of the four legs (warm-started), the servo feedforward, and building
  the JointCommand and GaitPhase. Measured while trotting at the trot scenario's speed.
* ``gait_ik_us``: the four-leg IK alone, for the same ticks' foot targets.
* ``gait_tick_cpu_us``: ``gait_tick_us`` in process CPU time: the same work without the time
  the OS gave to other processes (wall-clock p99 on a busy machine is mostly preemption).

The control period is 2000 µs at 500 Hz; the target is p99 < 1000 µs.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import msgspec
import numpy as np

from services.gait.ik import LegIK
from services.gait.service import build_loop
from shared.config import load_stack
from shared.config.robot import load_robot_params
from shared.messages import RobotState
from shared.robot import RobotModel
from shared.stats import percentiles_us
from thrustwalk.benchmarks.sample import sample_state

_WARMUP_TICKS = 500  # past the start delay: the legs are stepping


def _states(n: int, dt_s: float, vx_m_s: float) -> list[RobotState]:
    base = sample_state(0)
    return [
        msgspec.structs.replace(base, tick=k, t_s=k * dt_s, base_lin_vel_m_s=(vx_m_s, 0.0, 0.0))
        for k in range(n)
    ]


def bench_gait(args: argparse.Namespace) -> dict[str, Any]:
    """``gait_tick_us`` and ``gait_ik_us`` (p50/p99) over ``args.n`` ticks of trotting."""
    cfg = load_stack([], scenario="trot")
    loop = build_loop(cfg)
    states = _states(_WARMUP_TICKS + args.n, cfg.rates.control_dt_s, cfg.scenario.cmd_vel[0])
    tick_s: list[float] = []
    cpu_s: list[float] = []
    targets: list[np.ndarray] = []
    warm: list[np.ndarray] = []
    for k, state in enumerate(states):
        q_prev = loop.controller.last_output.q_ik_rad
        c0 = time.process_time()
        t0 = time.perf_counter()
        loop.on_state(state)
        elapsed = time.perf_counter() - t0
        cpu = time.process_time() - c0
        if k >= _WARMUP_TICKS:
            tick_s.append(elapsed)
            cpu_s.append(cpu)
            targets.append(loop.controller.last_output.foot_targets_m)
            warm.append(q_prev)
    params = load_robot_params(cfg.path(cfg.robot_model))
    ik = LegIK(RobotModel.load(params.urdf_path(Path(cfg.configs_dir))), cfg.gait.ik)
    ik_s: list[float] = []
    for target, q0 in zip(targets, warm, strict=True):
        t0 = time.perf_counter()
        ik.solve(target, q0)
        ik_s.append(time.perf_counter() - t0)
    return {
        "gait_tick_us": percentiles_us(tick_s),
        "gait_tick_cpu_us": percentiles_us(cpu_s),
        "gait_ik_us": percentiles_us(ik_s),
    }


def bench_gait_tick(args: argparse.Namespace) -> dict[str, Any]:
    """``gait_tick_us`` (and its CPU time) of ``bench_gait``, with the number of ticks."""
    out = bench_gait(args)
    return {
        "gait_tick_us": {**out["gait_tick_us"], "n": int(args.n)},
        "gait_tick_cpu_us": out["gait_tick_cpu_us"],
    }
