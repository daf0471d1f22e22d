"""The lockstep stack in ONE process: the services' own cores, wired without the bus.

``thrustwalk.episode.run_episode`` runs every service as its own process on a private router; in
lockstep the plant waits for each reply, so an episode is a strictly sequential chain
state(k) -> crd(k) -> thrust(k), joints(k) -> step. This module runs the same chain with direct
calls to the same objects the service shells build (``services.gait.service.build_loop``,
``services.mpc.service.build_loop``, ``services.crd.core.CrdPredictor``, the sim's
``Plant`` and ``CommandInbox``), in the order the sim's lockstep loop applies them. Messages
are the same msgspec structs (JSON float round trips are exact), so the states are identical
to the distributed run: ``tests/integration/test_experiments_eval.py`` checks that metric
for metric (with the OSQP backend: proxsuite's answers vary in their last bits between two
identical episodes, in any runner). What it skips is the transport: no router, no 4-5 processes per episode, and
on a loaded 2-core machine that is the difference between ~0.1 and ~0.4 real-time factor.

It exists for the sweep (480 episodes); single evaluations use the real distributed stack.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any

import numpy as np

from shared.config.robot import load_robot_params
from thrustwalk.episode import CONTROLLER_SERVICES, EpisodeResult, EpisodeSpec
from thrustwalk.metrics import EpisodeMetrics

if TYPE_CHECKING:
    from shared.config.stack import StackConfig
    from shared.messages import RobotState


class Chain:
    """One episode's objects: plant, inbox, and the controller cores the spec names."""

    def __init__(self, cfg: StackConfig, controller: str) -> None:
        # Heavy imports (PyBullet, Pinocchio, OSQP, the CRD network) only when a chain is built.
        from services.gait.service import build_loop as build_gait  # noqa: PLC0415
        from services.mpc.service import build_loop as build_mpc  # noqa: PLC0415
        from services.sim.plant import Plant  # noqa: PLC0415
        from shared.bus import DropCounter  # noqa: PLC0415
        from shared.inbox import plant_inbox  # noqa: PLC0415
        from shared.robot import RobotModel  # noqa: PLC0415
        from shared.ticks import schedule  # noqa: PLC0415

        services = CONTROLLER_SERVICES[controller]
        self.plant = Plant(cfg)
        model = RobotModel.load(self.plant.urdf)
        due = schedule(cfg.rates, services)
        self.drops = DropCounter()
        self.inbox = plant_inbox(
            model,
            stand_rad=self.plant.stand_rad,
            thruster=self.plant.params.thruster,
            safety=cfg.sim.safety,
            control_hz=cfg.rates.control_hz,
            drops=self.drops,
            due=due,
            stand_height_m=self.plant.params.stand.base_height_m,
        )
        self.gait = build_gait(cfg) if "gait" in services else None
        self.mpc = build_mpc(cfg) if "mpc" in services else None
        self.crd: Any = _build_crd(cfg) if "crd" in services else None

    @property
    def state(self) -> RobotState:
        """The plant's current state."""
        return self.plant.state

    def step(self, state: RobotState) -> RobotState:
        """Answer ``state`` the way the services do, then advance the plant one tick."""
        tick = state.tick
        if self.crd is not None and self.mpc is not None and tick % self.mpc.every == 0:
            for reply in self.mpc.on_crd(self.crd.predict(state)):
                self.inbox.on_thrust(reply.thrust, tick)
        if self.mpc is not None:
            for reply in self.mpc.on_state(state, 0.0):
                self.inbox.on_thrust(reply.thrust, tick)
        if self.gait is not None:
            self.inbox.on_joints(self.gait.on_state(state).joints, tick)
        sel = self.inbox.select(tick)
        new = self.plant.step(
            sel.joint_target_rad,
            sel.prop_speed_rad_s,
            ages=(sel.joint_age_ticks, sel.thrust_age_ticks),
            estop=sel.estop,
        )
        self.inbox.observe(new)  # the plant's fall detection, as the sim service's step
        return new

    def estop(self, engaged: bool, reason: str = "") -> None:
        """Deliver ``control/estop`` to everything that subscribes to it: the plant's inbox, the
        gait and the MPC (its zero-thrust answers to waiting states go to the inbox as well).
        Between two steps, i.e. before the controllers answer the current state."""
        from shared.messages import EStop  # noqa: PLC0415

        tick = self.state.tick
        self.inbox.on_estop(EStop(engaged=engaged, reason=reason))
        if self.gait is not None:
            self.gait.set_estop(engaged)
        if self.mpc is not None:
            for reply in self.mpc.on_estop(engaged):
                self.inbox.on_thrust(reply.thrust, tick)

    def close(self) -> None:
        """Free the PyBullet client."""
        self.plant.close()


def _build_crd(cfg: StackConfig) -> Any:
    """The crd service's core for ``cfg`` (``crd.checkpoint``), as the service builds it."""
    from pathlib import Path  # noqa: PLC0415

    from services.crd.core import CrdPredictor  # noqa: PLC0415
    from services.crd.model import open_inference  # noqa: PLC0415
    from shared.crd_checkpoint import load_checkpoint, resolve_checkpoint_path  # noqa: PLC0415
    from shared.robot import load_robot  # noqa: PLC0415

    ckpt = load_checkpoint(resolve_checkpoint_path(cfg.crd.checkpoint, Path(cfg.configs_dir)))
    model, params = load_robot(cfg)
    return CrdPredictor(model, params, open_inference(ckpt))


def run_to(
    chain: Chain, metrics: EpisodeMetrics, end_tick: int, *, stop_on_fall: bool
) -> tuple[bool, float]:
    """Step ``chain`` from its current state to ``end_tick`` (adding every new state to
    ``metrics``); returns (stopped at a fall, wall seconds)."""
    t_start = time.monotonic()
    state = chain.state
    while state.tick < end_tick:
        state = chain.step(state)
        metrics.add(state)
        if stop_on_fall and metrics.fall_time_s is not None:
            return True, time.monotonic() - t_start
    return False, time.monotonic() - t_start


def summary(
    spec: EpisodeSpec, cfg: StackConfig, metrics: EpisodeMetrics, chain: Chain, **extra: Any
) -> dict[str, Any]:
    """The ``run_episode`` metrics keys, plus ``extra`` (wall times, stopped_on_fall)."""
    return {
        "scenario": spec.scenario,
        "controller": spec.controller,
        "seed": spec.seed,
        "duration_s": cfg.scenario.duration_s,
        **metrics.summary(),
        **extra,
        "dropped_commands": chain.drops.total(),
    }


def new_metrics(cfg: StackConfig, keep_trace: bool) -> EpisodeMetrics:
    """The accumulator ``run_episode`` uses, for ``cfg``'s robot."""
    stand_m = load_robot_params(cfg.path(cfg.robot_model)).stand.base_height_m
    return EpisodeMetrics(stand_m, keep_trace=keep_trace)


def run_inproc(
    spec: EpisodeSpec, *, keep_trace: bool = False, stop_on_fall: bool = False
) -> EpisodeResult:
    """Run ``spec`` in this process; the metrics have the keys of ``run_episode``'s.

    ``stop_on_fall`` ends the episode at the first fallen state (``stopped_on_fall`` says so);
    everything after a fall is lying on the ground, which no criterion here looks at.
    """
    cfg = spec.load()
    t0 = time.monotonic()
    metrics = new_metrics(cfg, keep_trace)
    chain = Chain(cfg, spec.controller)
    try:
        metrics.add(chain.state)
        end_tick = round(cfg.scenario.duration_s * cfg.rates.control_hz)
        stopped, wall_s = run_to(chain, metrics, end_tick, stop_on_fall=stop_on_fall)
    finally:
        chain.close()
    out = summary(
        spec,
        cfg,
        metrics,
        chain,
        wall_s=round(wall_s, 3),
        rtf=round(metrics.t_s / wall_s, 3) if wall_s > 0 else 0.0,
        total_wall_s=round(time.monotonic() - t0, 3),
        stopped_on_fall=stopped,
    )
    return EpisodeResult(out, metrics.trace, cfg)


def roll_arrays(result: EpisodeResult) -> tuple[np.ndarray, np.ndarray]:
    """(t_s, roll_rad) of a result kept with its trace."""
    if result.trace is None:
        raise ValueError("the episode was run without keep_trace")
    return np.asarray(result.trace.t_s), np.asarray(result.trace.roll_rad)
