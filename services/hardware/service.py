"""The hardware service shell: the same topics as the simulator, on the wall clock only.

Start-up: open the devices (``devices.open_devices``, or injected), build the plant (the
first servo reading is the pose to hold), enable the torque (not in a dry run), then tick at
``rates.control_hz``: every tick reads, decides, sends and publishes RobotState. A tick that
starts late by one period or more skips the missed ticks (counted) so ``t_s`` stays on the
wall clock; nothing is ever caught up with stale readings.

Inputs: JointCommand, ThrustCommand (through ``CommandInbox`` and the supervisor), EStop
(engaged: disarm at once from the handler and freeze the pose), ``control/arm`` (queryable,
``services.hardware.control``), Push and push requests (refused: no pushes on hardware) and
reset requests (refused).

Stop (SIGTERM/SIGINT, or ``run`` returning): disarm, keep ticking with the pose frozen for
``safety.shutdown_settle_s``, then torque off and close the devices. ``close`` repeats the
sequence without the settle if ``run`` never got to it.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from pathlib import Path
from typing import Literal

from services.hardware.devices import Devices, open_devices
from services.hardware.plant import HardwarePlant
from shared.config.robot import load_robot_params
from shared.messages import (
    ArmReply,
    ArmRequest,
    EStop,
    JointCommand,
    Push,
    PushAck,
    ResetReply,
    ResetRequest,
    ThrustCommand,
)
from shared.robot import RobotModel
from shared.router_watch import plant_router_watch
from shared.runtime import ServiceBase, ServiceContext
from shared.topics import (
    ARM,
    CMD_JOINTS,
    CMD_THRUST,
    PUSH,
    PUSH_REQUEST,
    RESET,
)

log = logging.getLogger(__name__)
NO_PUSH = "no pushes on hardware"


class HardwareService(ServiceBase):
    """The real robot (or its emulators) as the plant; see the module docstring."""

    def __init__(self, ctx: ServiceContext, devices: Devices | None = None) -> None:
        """Open (or take) the devices, build the plant, subscribe and serve."""
        super().__init__(ctx)
        cfg = ctx.cfg
        if cfg.lockstep.enabled:
            raise ValueError(
                "the hardware plant runs on the wall clock: set lockstep.enabled=false"
            )
        params = load_robot_params(cfg.path(cfg.robot_model))
        model = RobotModel.load(params.urdf_path(Path(cfg.configs_dir)))
        self.devices = devices if devices is not None else open_devices(cfg, model)
        self.hw = cfg.hardware
        try:
            self.plant = HardwarePlant(
                cfg,
                params=params,
                model=model,
                servo=self.devices.servo,
                fc=self.devices.fc,
                drops=ctx.bus.drops,
            )
            self.devices.servo.set_torque(True)
        except Exception:
            self.devices.close()
            raise
        if self.hw.dry_run:
            log.warning("DRY RUN: reading the devices, writing nothing")
        if cfg.scenario.pushes:
            log.warning(
                "scenario pushes are not applied on hardware (%d ignored)", len(cfg.scenario.pushes)
            )
        self.tick = 0
        self.counters = {"overruns": 0, "skipped_ticks": 0}
        self._closed = False
        self._pub = ctx.bus.state_publisher(cfg.rates.control_per_mpc)
        bus, lock = ctx.bus, ctx.lock
        bus.subscribe(CMD_JOINTS, self._on_joints, lock=lock)
        bus.subscribe(CMD_THRUST, self._on_thrust, lock=lock)
        bus.subscribe_estop(self._on_estop, lock=lock)
        bus.subscribe(PUSH, self._on_push, lock=lock)
        bus.serve(PUSH_REQUEST, self._refuse_push, lock=lock)
        bus.serve(RESET, self._refuse_reset, lock=lock)
        lost_s = cfg.hardware.safety.commands.router_lost_s
        on_router = self.plant.inbox.on_router
        self.router = plant_router_watch(bus.session, lost_s, on_router, lock, ctx.stop)
        bus.serve(ARM, self._on_arm)  # not under ctx.lock: it waits for the FC

    # -- handlers -------------------------------------------------------------------------

    def _on_joints(self, cmd: JointCommand) -> None:
        self.plant.inbox.on_joints(cmd, self.tick)

    def _on_thrust(self, cmd: ThrustCommand) -> None:
        self.plant.inbox.on_thrust(cmd, self.tick)

    def _on_estop(self, msg: EStop) -> None:
        self.plant.inbox.on_estop(msg)
        if msg.engaged:
            self.plant.supervisor.disarm(f"e-stop: {msg.reason or 'engaged'}")
            self.devices.fc.disarm()
        log.warning("e-stop %s (%s)", "ENGAGED" if msg.engaged else "released", msg.reason)

    def _refuse_push(self, push: Push) -> PushAck:
        self.ctx.bus.drops.count(PUSH.name, "refused", NO_PUSH)
        return PushAck(push_id=push.push_id, accepted=False, reason=NO_PUSH)

    def _on_push(self, push: Push) -> None:
        self._refuse_push(push)

    def _refuse_reset(self, _req: ResetRequest) -> ResetReply:
        return ResetReply(ok=False, tick=self.tick, reason="the hardware plant cannot be reset")

    def _on_arm(self, req: ArmRequest) -> ArmReply:
        sup, lock = self.plant.supervisor, self.ctx.lock
        if not req.arm:
            with lock:
                sup.disarm(f"disarm requested{': ' + req.reason if req.reason else ''}")
            self.devices.fc.disarm()
            log.info("disarmed on request (%s)", req.reason)
            return ArmReply(accepted=True, armed=False)
        with lock:
            why = sup.why_not_arm(self.plant.faults, self.plant.inbox.estop)
            if why:
                return ArmReply(accepted=False, armed=False, reason=why)
            if sup.armed:
                return ArmReply(accepted=True, armed=True, reason="already armed")
            token = sup.begin_arm()
        ok, reason = self.devices.fc.arm()
        with lock:
            if ok and sup.finish_arm(token, self.tick + 1):
                log.warning("ARMED (%s) %s", req.reason, reason)
                return ArmReply(accepted=True, armed=True, reason=reason)
        if ok:
            self.devices.fc.disarm()  # disarmed (e-stop, fault) while the FC was arming
            reason = f"disarmed while arming: {sup.reason}"
        return ArmReply(accepted=False, armed=False, reason=reason)

    # -- loop -----------------------------------------------------------------------------

    def _step(self) -> None:
        t0 = time.perf_counter()
        with self.ctx.lock:
            state = self.plant.step(self.tick)
        self.ctx.stats.record(time.perf_counter() - t0)
        self._pub.put(state)

    def _tick_until(self, done: Callable[[], bool]) -> None:
        dt = self.ctx.cfg.rates.control_dt_s
        anchor, anchor_tick = time.monotonic(), self.tick
        while not done():
            self.tick += 1
            late = time.monotonic() - (anchor + (self.tick - anchor_tick) * dt)
            if late < 0:
                time.sleep(-late)
            elif late >= dt:
                missed = int(late / dt)
                self.counters["overruns"] += 1
                self.counters["skipped_ticks"] += missed
                self.tick += missed
            self._step()

    def run(self) -> None:
        """Tick until stopped, then the shutdown sequence."""
        self.router.start()
        self._step()
        self._tick_until(self.ctx.stop.is_set)
        self._shutdown(settle=True)

    def _shutdown(self, settle: bool) -> None:
        if self._closed:
            return
        self._closed = True
        with self.ctx.lock:
            self.plant.supervisor.disarm("shutdown")
            self.plant.supervisor.holding = True
        self.devices.fc.disarm()
        if settle:
            end = time.monotonic() + self.hw.safety.shutdown_settle_s
            self._tick_until(lambda: time.monotonic() >= end)
        try:
            self.devices.servo.set_torque(False)
        finally:
            self.devices.close()
        log.info("disarmed, torque off, devices closed")

    # -- health ---------------------------------------------------------------------------

    def health_extra(self) -> dict[str, float]:
        """Arming, link ages, loop counters, per-joint counters, ESC commands."""
        plant = self.plant
        snap = self.devices.fc.snapshot()
        out = {
            "tick": float(self.tick),
            "armed": float(plant.supervisor.armed),
            **plant.inbox.estop_gauges(),
            "dry_run": float(self.hw.dry_run),
            "emulated": float(self.hw.emulate),
            "servo_bus_ms": round(plant.last_reading.bus_time_s * 1e3, 3),
            "fc_heartbeat_age_s": round(min(snap.heartbeat_age_s, 1e6), 3),
            "fc_attitude_age_ms": round(min(snap.attitude_age_s, 1e6) * 1e3, 1),
            **{k: float(v) for k, v in self.counters.items()},
            **{f"esc{i}_pwm_us": float(v) for i, v in enumerate(plant.sent_pwm)},
            **self.devices.servo.gauges(),
            **self.devices.fc.gauges(),
        }
        return out

    def health_status(self) -> tuple[Literal["ok", "degraded", "fault"], str]:
        """Fault on any device fault; degraded in e-stop or dry run; ok says armed or not."""
        plant = self.plant
        if plant.faults:
            return "fault", "; ".join(plant.faults)
        estop = plant.inbox.estop_detail()
        if estop:
            return "degraded", estop
        if self.hw.dry_run:
            return "degraded", "dry run: nothing is written to the devices"
        sup = plant.supervisor
        return "ok", "armed" if sup.armed else f"disarmed ({sup.reason})"

    def close(self) -> None:
        """Disarm and torque off now if ``run`` did not (e.g. it raised)."""
        self._shutdown(settle=False)
