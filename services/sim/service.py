"""The sim service shell: bus in, Plant in the middle, RobotState out, on one of two clocks.

* Lockstep (``lockstep.enabled``): wait until every configured service is alive (so the
  controllers AND observers such as the recorder see tick 0), then per tick: publish state(k),
  wait for the commands ``shared.ticks.schedule`` says are due at k (resending state(k) every
  ``resend_after_s`` in case a subscription was not matched yet; ``LockstepTimeoutError``
  after ``reply_timeout_s``), apply, step. After ``scenario.duration_s`` of sim time and the
  final state, ``run`` returns (exit code 0).
* Realtime: step on the wall clock at the control rate with the latest commands; a tick
  stepped more than one period late counts as an ``overrun`` (the loop catches up), and beyond
  ``sim.realtime_max_lag_ticks`` of lag the ticks are skipped (counted, the clock slips).
  Both are deadline misses: Health carries the counters and the miss rate over the last
  ``sim.deadline.window_s``, and says ``degraded`` while that rate is above
  ``sim.deadline.max_miss_rate``.

Every state goes out through ``Bus.state_publisher``: on ``STATE`` every tick, and also on
``STATE_MPC`` on the MPC's ticks (crd, mpc and the dashboard read only that one).

Handlers run under ``ctx.lock``; the loop holds it only while stepping, never while waiting.
Health's timing statistics are the per-tick step cost (commands are too cheap to matter), so
``loop_hz`` is the tick rate.
"""

from __future__ import annotations

import logging
import math
import time
from typing import Literal

from services.sim.plant import Plant
from shared.inbox import Selection, Verdict, plant_inbox
from shared.messages import (
    EStop,
    JointCommand,
    Push,
    PushAck,
    ResetReply,
    ResetRequest,
    RobotState,
    ThrustCommand,
)
from shared.robot import RobotModel
from shared.router_watch import plant_router_watch
from shared.runtime import ServiceBase, ServiceContext
from shared.stats import MissWindow
from shared.ticks import LockstepTimeoutError, TickBarrier, schedule
from shared.topics import CMD_JOINTS, CMD_THRUST, PUSH, PUSH_REQUEST, RESET

log = logging.getLogger(__name__)
_POLL_S = 0.02  # barrier wait slice: how fast a reset or a stop is noticed while waiting
_LINGER_S = 0.3  # after the final state, before the session closes (let it leave)


class StartupTimeoutError(RuntimeError):
    """Lockstep could not start: services it needs are not alive."""


class SimService(ServiceBase):
    """The PyBullet plant on the bus (see the module docstring)."""

    def __init__(self, ctx: ServiceContext) -> None:
        """Build the plant and the inbox; subscribe and serve (before the liveliness token)."""
        super().__init__(ctx)
        cfg = ctx.cfg
        self.plant = Plant(cfg)
        self.due = schedule(cfg.rates, cfg.services) if cfg.lockstep.enabled else ()
        model = RobotModel.load(self.plant.urdf)
        self.inbox = plant_inbox(
            model,
            stand_rad=self.plant.stand_rad,
            thruster=self.plant.params.thruster,
            safety=cfg.sim.safety,
            control_hz=cfg.rates.control_hz,
            drops=ctx.bus.drops,
            due=self.due if cfg.lockstep.enabled else None,
            stand_height_m=self.plant.params.stand.base_height_m,
        )
        self.barrier = TickBarrier(self.due)
        self._pub = ctx.bus.state_publisher(cfg.rates.control_per_mpc)
        self._generation = 0  # bumped by every reset
        self._selection: Selection | None = None
        self._ticks_stepped = 0
        self._rtf_mark = (time.monotonic(), 0)
        self.counters = {"overruns": 0, "skipped_ticks": 0, "resends": 0}
        self.misses = MissWindow(cfg.sim.deadline.window_s, cfg.rates.control_hz)
        self._age_max = [-1, -1]  # oldest joint / thrust command applied since the last Health
        bus, lock = ctx.bus, ctx.lock
        bus.subscribe(CMD_JOINTS, self._on_joints, lock=lock)
        bus.subscribe(CMD_THRUST, self._on_thrust, lock=lock)
        self._push_gate_step = 0  # before this physics step the flood bounds refuse every push
        self._physics_per_tick = cfg.rates.physics_per_control
        bus.subscribe(PUSH, self._on_push, lock=lock, admit=self._admit_push)
        bus.subscribe_estop(self._on_estop, lock=lock)
        bus.serve(PUSH_REQUEST, self._on_push_request, lock=lock)
        bus.serve(RESET, self._on_reset, lock=lock)
        self.router = plant_router_watch(
            bus.session, cfg.sim.safety.router_lost_s, self.inbox.on_router, lock, ctx.stop
        )

    # ------------------------------------------------------------------------------ handlers

    def _on_joints(self, cmd: JointCommand) -> None:
        if self.inbox.on_joints(cmd, self.plant.tick) is not Verdict.IGNORED:
            self.barrier.arrived(CMD_JOINTS.name, cmd.tick)

    def _on_thrust(self, cmd: ThrustCommand) -> None:
        if self.inbox.on_thrust(cmd, self.plant.tick) is not Verdict.IGNORED:
            self.barrier.arrived(CMD_THRUST.name, cmd.tick)

    def _on_estop(self, msg: EStop) -> None:
        was = self.inbox.estop
        self.inbox.on_estop(msg)
        if self.inbox.estop != was:  # repeats change nothing: not logged (a flood stays quiet)
            log.warning("e-stop %s (%s)", "ENGAGED" if msg.engaged else "released", msg.reason)

    def _on_push_request(self, push: Push) -> PushAck:
        ack = self.plant.request_push(push)
        if not ack.accepted:
            self.ctx.bus.drops.count(PUSH.name, "refused", ack.reason)
        return ack

    def _on_push(self, push: Push) -> None:
        ack = self._on_push_request(push)
        if ack.accepted:
            log.info("push %s accepted from t=%.3f s", ack.push_id, ack.start_s)
        self._push_gate_step = self.plant.pushes.flood_clear_step(self.plant.step_index)

    def _admit_push(self) -> str:
        """On Zenoh's thread, unlocked (two ints read): a push's refusal while the flood
        bounds refuse every one, before it is decoded or waits for the step's lock. A tick
        that is being stepped may end past the gate, so the gate holds only a tick before."""
        if self.plant.step_index + self._physics_per_tick < self._push_gate_step:
            return "the flood bounds refuse every push for now (sim.push max_pending, max_per_s)"
        return ""

    @property
    def pushes_refused(self) -> int:
        """Pushes refused since the start, read or not: every refusal is counted as a drop."""
        return self.ctx.bus.drops.snapshot().get(f"{PUSH.name}:refused", 0)

    def _on_reset(self, req: ResetRequest) -> ResetReply:
        self._push_gate_step = 0  # the schedule empties: a push that waits for the reset is read
        try:
            self.plant.reset(req.seed, req.base_xy_offset_m)
        except ValueError as err:
            return ResetReply(ok=False, reason=str(err))
        self.inbox.reset()
        self.barrier.reset()
        self._generation += 1
        log.info("reset: seed %d, xy offset %s", req.seed, req.base_xy_offset_m)
        return ResetReply(ok=True, tick=0)

    # ------------------------------------------------------------------------------ loop

    def run(self) -> None:
        """Run the plant on the configured clock until the episode ends or stop is set."""
        self.router.start()
        if self.ctx.cfg.lockstep.enabled:
            self._run_lockstep()
        else:
            self._run_realtime()

    def _step(self) -> RobotState:
        """Apply the selected commands and advance one tick (call with ``ctx.lock`` held)."""
        t0 = time.perf_counter()
        sel = self.inbox.select(self.plant.tick)
        self._selection = sel
        state = self.plant.step(
            sel.joint_target_rad,
            sel.prop_speed_rad_s,
            ages=(sel.joint_age_ticks, sel.thrust_age_ticks),
            estop=sel.estop,
        )
        if not math.isfinite(state.t_s + sum(state.base_pos_m) + sum(state.joint_pos_rad)):
            raise RuntimeError(f"the plant's state at tick {state.tick} is not finite")
        if self.inbox.observe(state):
            log.error("%s: thrust 0, joints held until a reset", self.inbox.fault_reason)
        ages = self._age_max
        ages[0] = max(ages[0], sel.joint_age_ticks)
        ages[1] = max(ages[1], sel.thrust_age_ticks)
        self._ticks_stepped += 1
        self.ctx.stats.record(time.perf_counter() - t0)
        return state

    def _await_services(self) -> None:
        """Block until every scheduled and configured service holds its liveliness token."""
        cfg, stop = self.ctx.cfg, self.ctx.stop
        need = {d.service for d in self.due} | set(cfg.services) | set(cfg.lockstep.observers)
        if not need:
            return
        missing = self.ctx.bus.wait_alive(need, cfg.lockstep.startup_timeout_s, abort=stop.is_set)
        if missing and not stop.is_set():
            raise StartupTimeoutError(
                f"lockstep: {', '.join(sorted(missing))} not alive after "
                f"{cfg.lockstep.startup_timeout_s} s (lockstep.startup_timeout_s)"
            )
        log.info("lockstep: %s alive, starting", ", ".join(sorted(need)))

    def _run_lockstep(self) -> None:
        cfg = self.ctx.cfg
        end_tick = round(cfg.scenario.duration_s * cfg.rates.control_hz)
        self._await_services()
        while not self.ctx.stop.is_set():
            with self.ctx.lock:
                state, generation = self.plant.state, self._generation
            self._pub.put(state)
            if state.tick >= end_tick:
                log.info("episode done: %d ticks, %.3f s of sim time", state.tick, state.t_s)
                time.sleep(_LINGER_S)
                return
            if not self._await_tick(state, generation):
                continue  # reset (restart from state 0) or stop
            with self.ctx.lock:
                if generation == self._generation:
                    self._step()

    def _await_tick(self, state: RobotState, generation: int) -> bool:
        """Wait for the commands due at ``state.tick``; False if a reset or stop came first."""
        ls = self.ctx.cfg.lockstep
        start = last = time.monotonic()
        while True:
            missing = self.barrier.wait(state.tick, _POLL_S)
            if not missing:
                return True
            if self.ctx.stop.is_set() or generation != self._generation:
                return False
            now = time.monotonic()
            if now - start > ls.reply_timeout_s:
                raise LockstepTimeoutError(state.tick, missing, ls.reply_timeout_s)
            if now - last >= ls.resend_after_s:
                self._pub.put(state)
                self.counters["resends"] += 1
                last = now

    def _run_realtime(self) -> None:
        cfg, stop = self.ctx.cfg, self.ctx.stop
        dt_s = cfg.rates.control_dt_s
        max_lag = cfg.sim.realtime_max_lag_ticks
        with self.ctx.lock:
            state, generation = self.plant.state, self._generation
        anchor_wall, anchor_tick = time.monotonic(), state.tick
        self._pub.put(state)
        while not stop.is_set():
            deadline = anchor_wall + (state.tick + 1 - anchor_tick) * dt_s
            now = time.monotonic()
            late_s = now - deadline
            if late_s < 0:
                if stop.wait(-late_s):
                    break
            elif late_s > dt_s:
                self.counters["overruns"] += 1
                skipped = 0
                if late_s > max_lag * dt_s:  # give up catching up: slip the clock
                    skipped = int(late_s / dt_s)
                    self.counters["skipped_ticks"] += skipped
                    anchor_wall, anchor_tick = now, state.tick
                self.misses.add(now, 1, skipped)
            with self.ctx.lock:
                if generation != self._generation:  # reset: tick 0, new clock anchor
                    state, generation = self.plant.state, self._generation
                    anchor_wall, anchor_tick = time.monotonic(), state.tick
                else:
                    state = self._step()
            self._pub.put(state)

    # ------------------------------------------------------------------------------ health

    def health_extra(self) -> dict[str, float]:
        """rtf (sim s per wall s since the last report), tick, loop counters, deadline misses
        in the window (realtime), the oldest joint / thrust command applied since the last
        report (ticks; -1: none), domain draw."""
        now, ticks = time.monotonic(), self._ticks_stepped
        mark_t, mark_ticks = self._rtf_mark
        self._rtf_mark = (now, ticks)
        rtf = (ticks - mark_ticks) * self.ctx.cfg.rates.control_dt_s / max(now - mark_t, 1e-9)
        joint_age, thrust_age = self._age_max
        self._age_max = [-1, -1]
        out = {
            "rtf": round(rtf, 3),
            "tick": float(self.plant.tick),
            **{k: float(v) for k, v in self.counters.items()},
            "joint_cmd_age_max_ticks": float(joint_age),
            "thrust_cmd_age_max_ticks": float(thrust_age),
            "body_ground_contacts": float(self.plant.other_contacts),
            "pushes_pending": float(len(self.plant.pushes.pushes)),
            "pushes_refused": float(self.pushes_refused),
            **self.inbox.estop_gauges(),
            **self.inbox.fault_gauges(),
            **self.plant.domain.as_gauges(),
        }
        if not self.ctx.cfg.lockstep.enabled:
            out["deadline_miss_rate"] = round(self.misses.rate(now), 4)
        return out

    def deadline_status(self, now_s: float) -> str:
        """The reason to be degraded by deadline misses, or "" while within the limit."""
        if self.ctx.cfg.lockstep.enabled:
            return ""
        dl = self.ctx.cfg.sim.deadline
        rate = self.misses.rate(now_s)
        if rate <= dl.max_miss_rate:
            return ""
        late, skipped = self.misses.counts(now_s)
        return (
            f"deadline misses: {100 * rate:.1f} % of ticks in the last {dl.window_s:g} s "
            f"(> {100 * dl.max_miss_rate:g} %): {late} late, {skipped} skipped"
        )

    def health_status(self) -> tuple[Literal["ok", "degraded", "fault"], str]:
        """Fault after a declared fall (until a reset); degraded while the e-stop is engaged or
        releasing, commands have timed out, or (realtime) too many ticks missed their deadline."""
        if self.inbox.fault_reason:
            return "fault", f"{self.inbox.fault_reason}: thrust 0, joints held until a reset"
        sel = self._selection
        estop = self.inbox.estop_detail()
        if estop:
            return "degraded", estop
        if sel is not None and sel.joint_timed_out:
            return "degraded", f"joint commands {sel.joint_age_ticks} ticks old: holding the pose"
        if sel is not None and sel.thrust_timed_out:
            return "degraded", "thrust commands timed out: thrust 0"
        missed = self.deadline_status(time.monotonic())
        if missed:
            return "degraded", missed
        return "ok", ""

    def close(self) -> None:
        """Disconnect PyBullet."""
        self.plant.close()
