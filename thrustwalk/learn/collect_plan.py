"""What each data-collection episode does, drawn from (seed, index) only (pure, no I/O).

The paper's randomisation ("Simulation Setup"): uniform initial x/y offsets of the robot, and
external forces on the base along x and y with random start times, durations and magnitudes;
plus, here, both gaits, a random forward speed command, and (when the MPC supports it) random
thrust excitation on top of the nominal MPC so the data covers the thrust range.

``plan_episode(cfg, seed, i)`` depends on nothing else, so the same seed gives the same plan,
and with the lockstep stack the same recordings.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from shared.config.crd import CrdCollectConfig

PUSH_GAP_S = 0.2  # between the end of one push and the start of the next


@dataclass(frozen=True)
class PlannedPush:
    """One push on the base, world frame."""

    start_s: float
    duration_s: float
    force_n: tuple[float, float, float]


@dataclass(frozen=True)
class EpisodePlan:
    """Everything random about one episode."""

    index: int
    name: str
    robot: str
    sim_seed: int
    gait: str
    duration_s: float
    init_xy_m: tuple[float, float]
    cmd_vx_m_s: float
    pushes: tuple[PlannedPush, ...]
    excitation_seed: int
    excitation_std_n: float
    excitation_hold_s: float

    def overrides(self) -> list[str]:
        """``--set`` overrides that realise the plan (besides scenario, seed, duration)."""
        x, y = self.init_xy_m
        pushes = ",".join(
            f"{{start_s: {p.start_s!r}, duration_s: {p.duration_s!r}, "
            f"force_n: [{p.force_n[0]!r}, {p.force_n[1]!r}, {p.force_n[2]!r}]}}"
            for p in self.pushes
        )
        out = [
            f"robot={self.robot}",
            f"sim.domain.init_xy_offset_m=[[{x!r}, {x!r}], [{y!r}, {y!r}]]",
            f"scenario.pushes=[{pushes}]",
            f"scenario.cmd_vel=[{self.cmd_vx_m_s!r}, 0.0, 0.0]",
        ]
        if self.excitation_std_n > 0:
            out += [
                f"mpc.excitation.std_n={self.excitation_std_n!r}",
                f"mpc.excitation.hold_s={self.excitation_hold_s!r}",
                f"mpc.excitation.seed={self.excitation_seed}",
            ]
        return out

    def to_json(self) -> dict[str, Any]:
        """A JSON-able dict (the sidecar's ``plan``)."""
        return asdict(self)


def _u(rng: np.random.Generator, lo_hi: tuple[float, float]) -> float:
    return round(float(rng.uniform(lo_hi[0], lo_hi[1])), 4)


def _sequential(pushes: list[PlannedPush], duration_s: float) -> tuple[PlannedPush, ...]:
    """Sorted by start; a push that would overlap the previous one (the plant refuses
    stacked pushes) starts PUSH_GAP_S after it instead, or is dropped if it no longer fits."""
    out: list[PlannedPush] = []
    for p in sorted(pushes, key=lambda p: p.start_s):
        if out and p.start_s < out[-1].start_s + out[-1].duration_s + PUSH_GAP_S:
            start = round(out[-1].start_s + out[-1].duration_s + PUSH_GAP_S, 4)
            if start + p.duration_s > duration_s - 0.05:
                continue
            p = PlannedPush(start, p.duration_s, p.force_n)  # noqa: PLW2901
        out.append(p)
    return tuple(out)


def plan_episode(cfg: CrdCollectConfig, seed: int, index: int) -> EpisodePlan:
    """The plan of episode ``index`` of a collection with ``seed``.

    Gaits alternate by index (balanced); every other quantity comes from a generator seeded
    with (seed, index). Push starts are clipped to end before the episode does.
    """
    rng = np.random.default_rng([seed, index])
    gait = cfg.gaits[index % len(cfg.gaits)]
    n_pushes = int(rng.integers(cfg.n_pushes[0], cfg.n_pushes[1] + 1))
    pushes = []
    for _ in range(n_pushes):
        duration = _u(rng, cfg.push_duration_s)
        start = min(_u(rng, cfg.push_start_s), max(cfg.duration_s - duration - 0.05, 0.0))
        magnitude = _u(rng, cfg.push_force_n) * (1.0 if rng.random() < 0.5 else -1.0)
        axis = int(rng.integers(0, 2))  # 0: x, 1: y
        force = (magnitude, 0.0, 0.0) if axis == 0 else (0.0, magnitude, 0.0)
        pushes.append(PlannedPush(round(start, 4), duration, force))
    return EpisodePlan(
        index=index,
        name=f"episode_{index:04d}",
        robot=f"collect_{index}",
        sim_seed=int(rng.integers(0, 2**31 - 1)),
        gait=gait,
        duration_s=cfg.duration_s,
        init_xy_m=(_u(rng, cfg.init_x_m), _u(rng, cfg.init_y_m)),
        cmd_vx_m_s=_u(rng, cfg.cmd_vx_m_s),
        pushes=_sequential(pushes, cfg.duration_s),
        excitation_seed=int(rng.integers(0, 2**31 - 1)),
        excitation_std_n=cfg.excitation_std_n,
        excitation_hold_s=cfg.excitation_hold_s,
    )
