"""The gait service shell: RobotState / gait / e-stop in, JointCommand + GaitPhase out.

All logic lives in :class:`services.gait.loop.GaitLoop` (pure). This shell builds it from the
stack config (robot model, robot parameters, ``cfg.gait``, and the scenario's initial gait and
velocity), registers the handlers under ``ctx.lock`` so the core runs single-threaded, times
the state handler with ``ctx.handling()``, and publishes the JointCommand first (the plant
waits for it in lockstep), then the GaitPhase.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from services.gait.command import Command
from services.gait.controller import GaitController
from services.gait.loop import GaitLoop
from shared.config.robot import load_robot_params
from shared.config.stack import StackConfig
from shared.messages import EStop, GaitCommand, RobotState
from shared.robot import RobotModel
from shared.runtime import ServiceBase, ServiceContext
from shared.topics import CMD_JOINTS, CONTROL_GAIT, GAIT_PHASE, STATE


def build_loop(cfg: StackConfig) -> GaitLoop:
    """The pure core for ``cfg``, starting with the scenario's gait and velocity command."""
    params = load_robot_params(cfg.path(cfg.robot_model))
    robot = RobotModel.load(params.urdf_path(Path(cfg.configs_dir)))
    controller = GaitController(robot, params, cfg.gait)
    vx, vy, yaw_rate = cfg.scenario.cmd_vel
    return GaitLoop(controller, Command(cfg.scenario.gait, vx, vy, yaw_rate))


class GaitService(ServiceBase):
    """Raibert gait on the bus (see the module docstring)."""

    def __init__(self, ctx: ServiceContext) -> None:
        """Build the core, declare publishers, subscribe."""
        super().__init__(ctx)
        self.loop = build_loop(ctx.cfg)
        bus, lock = ctx.bus, ctx.lock
        self._joints = bus.publisher(CMD_JOINTS)
        self._phase = bus.publisher(GAIT_PHASE)
        bus.subscribe(STATE, self._on_state, lock=lock)
        bus.subscribe(CONTROL_GAIT, self._on_gait, lock=lock)
        bus.subscribe_estop(self._on_estop, lock=lock)

    def _on_state(self, state: RobotState) -> None:
        with self.ctx.handling():
            reply = self.loop.on_state(state)
            self._joints.put(reply.joints)
        self._phase.put(reply.phase)

    def _on_gait(self, msg: GaitCommand) -> None:
        try:
            self.loop.request(msg)
        except ValueError as err:
            self.ctx.bus.drops.count(CONTROL_GAIT.name, "unknown_gait", str(err))

    def _on_estop(self, msg: EStop) -> None:
        self.loop.set_estop(msg.engaged)

    def health_extra(self) -> dict[str, float]:
        """IK misses, plant resets, e-stop, the current tick."""
        with self.ctx.lock:
            last = self.loop.last_reply
            return {
                "ik_unreachable_ticks": float(self.loop.unreachable_ticks),
                "resets": float(self.loop.resets),
                "estop": float(self.loop.estop),
                "tick": float(last.joints.tick) if last is not None else -1.0,
            }

    def health_status(self) -> tuple[Literal["ok", "degraded", "fault"], str]:
        """Degraded while the e-stop holds or the IK cannot reach a target."""
        with self.ctx.lock:
            last = self.loop.last_reply
            if self.loop.estop:
                return "degraded", "e-stop: holding pose"
            if last is not None and not all(last.phase.ik_ok):
                return "degraded", "a foot target is out of reach"
        return "ok", ""
