"""A hand-written stand-in for sim + MPC + CRD, for developing the dashboard without them.

``python -m tests.e2e.fake_plant [config args]``: publishes RobotState at the control rate on
the wall clock (a point mass on springs: a push along y moves it), answers PUSH_REQUEST and
RESET like the plant, and publishes MpcDiagnostics (echoing the requested mode) and
CrdPrediction at the MPC rate. Not used by the final browser test, which runs the real stack.
"""

from __future__ import annotations

import math
import threading
import time

import msgspec

from shared.messages import (
    ControllerMode,
    CrdPrediction,
    ModeCommand,
    MpcDiagnostics,
    Push,
    PushAck,
    ResetReply,
    ResetRequest,
)
from shared.runtime import ServiceBase, ServiceContext, service_main
from shared.topics import CONTROL_MODE, CRD_PREDICTION, MPC_DIAGNOSTICS, PUSH_REQUEST, RESET
from thrustwalk.benchmarks.sample import sample_state

MASS_KG = 6.7
MAX_FORCE_N = 40.0


class FakePlant(ServiceBase):
    """Point-mass plant with a roll spring; realtime; pushes and resets like the real plant."""

    def __init__(self, ctx: ServiceContext) -> None:
        super().__init__(ctx)
        self._state_pub = ctx.bus.state_publisher(ctx.cfg.rates.control_per_mpc)
        self._mpc_pub = ctx.bus.publisher(MPC_DIAGNOSTICS)
        self._crd_pub = ctx.bus.publisher(CRD_PREDICTION)
        self._lock = threading.Lock()
        self._mode: ControllerMode = ctx.cfg.mpc.mode
        self._push: tuple[tuple[float, float, float], float, float] | None = None
        self._reset()
        ctx.bus.serve(PUSH_REQUEST, self.on_push)
        ctx.bus.serve(RESET, self.on_reset)
        ctx.bus.subscribe(CONTROL_MODE, self.on_mode)

    def _reset(self) -> None:
        self.tick, self.y, self.vy = 0, 0.0, 0.0

    def on_push(self, push: Push) -> PushAck:
        if math.dist(push.force_world_n, (0.0, 0.0, 0.0)) > MAX_FORCE_N:
            return PushAck(push_id=push.push_id, accepted=False, reason="above 40 N")
        with self._lock:
            t = self.tick * self.ctx.cfg.rates.control_dt_s
            start = push.start_s if push.start_s is not None else t
            self._push = (push.force_world_n, start, start + push.duration_s)
        return PushAck(push_id=push.push_id, accepted=True, start_s=start)

    def on_reset(self, _req: ResetRequest) -> ResetReply:
        with self._lock:
            self._reset()
        return ResetReply(ok=True, tick=0)

    def on_mode(self, cmd: ModeCommand) -> None:
        self._mode = cmd.mode

    def _step(self, dt: float) -> tuple[float, float, float]:
        t = self.tick * dt
        force = (0.0, 0.0, 0.0)
        if self._push is not None and self._push[1] <= t < self._push[2]:
            force = self._push[0]
        acc = force[1] / MASS_KG - 4.0 * self.y - 2.0 * self.vy
        self.vy += acc * dt
        self.y += self.vy * dt
        self.tick += 1
        return force

    def run(self) -> None:
        dt = self.ctx.cfg.rates.control_dt_s
        every = self.ctx.cfg.rates.control_per_mpc
        base = sample_state(0)
        t0 = time.perf_counter()
        while not self.ctx.stop.is_set():
            with self._lock:
                tick = self.tick
                force = self._step(dt)
                y, vy = self.y, self.vy
            phase = (tick * dt * 2.0) % 1.0
            contact = (phase < 0.5, phase >= 0.5, phase >= 0.5, phase < 0.5)
            roll = 0.05 * math.sin(tick * dt * 3.0) + 0.5 * vy
            thrust = tuple(max(0.0, 5.0 + 5.0 * math.sin(tick * dt * 2.0 + k)) for k in range(4))
            state = msgspec.structs.replace(
                base,
                tick=tick,
                t_s=tick * dt,
                base_pos_m=(0.0, y, 0.47),
                base_rpy_rad=(roll, 0.0, 0.0),
                base_quat_xyzw=(math.sin(roll / 2), 0.0, 0.0, math.cos(roll / 2)),
                base_lin_vel_m_s=(0.0, vy, 0.0),
                thrust_n=thrust,
                push_force_world_n=force,
                foot_contact=contact,
            )
            self._state_pub.put(state)
            if tick % every == 0:
                self._publish_mpc(tick, roll, thrust, contact)
            left = t0 + (tick + 1) * dt - time.perf_counter()
            if left > 0:
                self.ctx.stop.wait(left)

    def _publish_mpc(
        self, tick: int, roll: float, thrust: tuple[float, ...], contact: tuple[bool, ...]
    ) -> None:
        self._mpc_pub.put(
            MpcDiagnostics(
                tick=tick,
                mode_requested=self._mode,
                mode_used=self._mode,
                status="solved",
                iterations=5,
                solve_us=50.0,
                horizon_dt_s=0.01,
                pred_roll_rad=(roll * 0.9,) * 10,
                pred_pitch_rad=(0.0,) * 10,
                pred_yaw_rad=(0.0,) * 10,
                residual_ang_acc_rad_s2=(0.0, 0.0, 0.0),
                thrust_n=thrust,
            )
        )
        self._crd_pub.put(
            CrdPrediction(
                tick=tick,
                force_body_n=(0.0, 0.0, 16.0) * 4,
                contact_prob=tuple(0.9 if c else 0.1 for c in contact),
                residual_ang_acc_rad_s2=(0.3 * math.sin(tick * 0.01), 0.0, 0.0),
                model_id="fake",
                infer_us=20.0,
            )
        )


if __name__ == "__main__":
    raise SystemExit(service_main("sim", FakePlant))
