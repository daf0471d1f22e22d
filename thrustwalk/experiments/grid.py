"""Push trials: one scenario episode with one push, and the grids of E2 and the sweep.

A trial is plain data. ``PushTrial.spec`` turns it into the ``EpisodeSpec`` both episode
backends run: the protocol's scenario with ``scenario.pushes`` and ``scenario.duration_s``
overridden, so the push is applied by the plant from its own schedule (exactly like a
scenario's push; nothing in the loop sends it).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from shared.config import CONFIGS_DIR
from thrustwalk.episode import EpisodeSpec
from thrustwalk.experiments.protocol import Controller, Direction, PushProtocol

#: Unit push directions, WORLD frame (x forward, y left, z up at the start of the episode).
DIRECTIONS: dict[Direction, tuple[float, float, float]] = {
    "+y": (0.0, 1.0, 0.0),
    "-y": (0.0, -1.0, 0.0),
    "+x": (1.0, 0.0, 0.0),
    "-x": (-1.0, 0.0, 0.0),
}


@dataclass(frozen=True)
class PushTrial:
    """One push-recovery episode: controller, push (force, direction, onset), seed, window."""

    controller: Controller
    force_n: float
    direction: Direction
    seed: int
    onset_s: float
    duration_s: float
    window_s: float

    @property
    def end_s(self) -> float:
        """When the push stops [s of sim time]."""
        return self.onset_s + self.duration_s

    @property
    def episode_s(self) -> float:
        """Episode length: the recovery window after the push ends."""
        return round(self.end_s + self.window_s, 6)

    @property
    def force_vector_n(self) -> tuple[float, float, float]:
        """The world-frame push force."""
        ux, uy, uz = DIRECTIONS[self.direction]
        f = self.force_n
        return (f * ux + 0.0, f * uy + 0.0, f * uz + 0.0)  # + 0.0: no -0.0 in the YAML

    @property
    def key(self) -> str:
        """A stable name, e.g. ``nominal/15N/+y/s0``."""
        return f"{self.controller}/{self.force_n:g}N/{self.direction}/s{self.seed}"

    def overrides(self) -> tuple[str, ...]:
        """The scenario overrides that schedule this push and end the episode."""
        fx, fy, fz = self.force_vector_n
        push = (
            f"{{start_s: {self.onset_s!r}, duration_s: {self.duration_s!r}, "
            f"force_n: [{fx!r}, {fy!r}, {fz!r}]}}"
        )
        return (f"scenario.pushes=[{push}]", f"scenario.duration_s={self.episode_s!r}")

    def spec(
        self, scenario: str, extra: tuple[str, ...] = (), configs_dir: Path = CONFIGS_DIR
    ) -> EpisodeSpec:
        """The episode to run (``extra``: more ``--set`` overrides, e.g. from the command line)."""
        return EpisodeSpec(
            scenario=scenario,
            controller=self.controller,
            seed=self.seed,
            overrides=(*self.overrides(), *extra),
            configs_dir=configs_dir,
        )


def onset_s(protocol: PushProtocol, seed: int, gait_period_s: float) -> float:
    """Push onset of ``seed``: the protocol's onset plus (seed mod phases)/phases of a period."""
    phase = (seed % protocol.phases) / protocol.phases
    return round(protocol.onset_s + phase * gait_period_s, 6)


def trial(
    protocol: PushProtocol,
    *,
    controller: Controller,
    force_n: float,
    direction: Direction,
    seed: int,
    gait_period_s: float,
) -> PushTrial:
    """One trial of ``protocol``."""
    return PushTrial(
        controller=controller,
        force_n=float(force_n),
        direction=direction,
        seed=seed,
        onset_s=onset_s(protocol, seed, gait_period_s),
        duration_s=protocol.duration_s,
        window_s=protocol.window_s,
    )


def e2_trials(
    protocol: PushProtocol, controllers: tuple[Controller, ...], gait_period_s: float
) -> list[PushTrial]:
    """E2: the paper's push for every controller and seed."""
    case = protocol.e2
    return [
        trial(
            protocol,
            controller=c,
            force_n=case.force_n,
            direction=case.direction,
            seed=s,
            gait_period_s=gait_period_s,
        )
        for c in controllers
        for s in case.seeds
    ]


def sweep_trials(
    protocol: PushProtocol, controllers: tuple[Controller, ...], gait_period_s: float
) -> list[PushTrial]:
    """The sweep grid, controller-major (so a worker keeps running one controller)."""
    g = protocol.sweep
    return [
        trial(protocol, controller=c, force_n=f, direction=d, seed=s, gait_period_s=gait_period_s)
        for c in controllers
        for f in g.forces_n
        for d in g.directions
        for s in g.seeds
    ]
