"""The sim as a real process on a real router: lockstep, realtime, bad input, determinism.

Each test uses its own robot name, so tests sharing the module's router never see each other.
"""

from __future__ import annotations

import os
import signal
import threading
import time
from collections.abc import Iterator

import msgspec
import pytest

from shared.bus import Bus
from shared.config.zenoh import ZenohConfig
from shared.launcher import ProcessGroup, wait_until
from shared.messages import (
    Health,
    JointCommand,
    Push,
    ResetRequest,
    RobotState,
    ThrustCommand,
)
from shared.topics import CMD_JOINTS, CMD_THRUST, HEALTH, PUSH_REQUEST, RESET, STATE, STATE_MPC

pytestmark = pytest.mark.integration
STAND = (0.0, 0.6981, -1.0530) * 4
decode_state = msgspec.json.Decoder(RobotState).decode


class Sim:
    """One sim process on the module's router, for robot ``robot``."""

    def __init__(self, endpoint: str, robot: str, *sets: str) -> None:
        self.group = ProcessGroup(out=None)
        argv = ["--set", f"zenoh.router_endpoint={endpoint}", "--set", f"robot={robot}"]
        for text in ("sim.settle_s=0.2", *sets):
            argv += ["--set", text]
        self.child = self.group.start_service("sim", argv)

    def wait(self, timeout_s: float = 60.0) -> int:
        return self.child.proc.wait(timeout=timeout_s)

    def log(self) -> str:
        return "\n".join(self.child.tail)

    def stop(self) -> None:
        self.group.stop()


@pytest.fixture
def bus(router_endpoint: str, request: pytest.FixtureRequest) -> Iterator[Bus]:
    with Bus.open(ZenohConfig(router_endpoint=router_endpoint), request.node.name[:40]) as b:
        yield b


def _record(bus: Bus) -> list[bytes]:
    """Raw state payloads on ``bus``'s robot, in arrival order."""
    out: list[bytes] = []
    bus.subscribe_raw(STATE.key(bus.robot), lambda _k, payload: out.append(payload))
    return out


def _episode(endpoint: str, robot: str, *sets: str) -> list[bytes]:
    """A lockstep episode that waits for a 'probe' service (this test) before tick 0."""
    with Bus.open(ZenohConfig(router_endpoint=endpoint), robot) as bus:
        payloads = _record(bus)
        sim = Sim(endpoint, robot, "services=[probe]", *sets)
        try:
            assert wait_until(lambda: "sim" in bus.alive_services(0.3), 60.0), sim.log()
            bus.declare_alive("probe")
            assert sim.wait() == 0, sim.log()
        finally:
            sim.stop()
        time.sleep(0.2)
        return payloads


def test_lockstep_with_nothing_due_runs_the_scenario_and_exits_0(
    router_endpoint: str, bus: Bus
) -> None:
    payloads = _record(bus)
    sim = Sim(router_endpoint, bus.robot, "services=[]", "scenario.duration_s=1.0")
    try:
        assert sim.wait() == 0, sim.log()
    finally:
        sim.stop()
    assert wait_until(lambda: bool(payloads) and decode_state(payloads[-1]).tick == 500, 5.0)
    last = decode_state(payloads[-1])
    assert last.t_s == pytest.approx(1.0) and last.foot_contact == (True,) * 4


def test_same_seed_gives_identical_state_payloads(router_endpoint: str) -> None:
    sets = (
        "sim.seed=3",
        "scenario.duration_s=0.6",
        "sim.domain.mass_scale=[0.9, 1.1]",
        "sim.domain.init_xy_offset_m=[[-0.05, 0.05], [-0.05, 0.05]]",
        "scenario.pushes=[{start_s: 0.1, duration_s: 0.2, force_n: [0, 15, 0]}]",
    )
    first = _episode(router_endpoint, "det_a", *sets)
    second = _episode(router_endpoint, "det_b", *sets)
    assert len(first) == 301
    assert first == second
    other = _episode(router_endpoint, "det_c", *sets[1:], "sim.seed=4")
    assert other[0] != first[0]


def test_lockstep_waits_for_the_gait_and_names_it_when_it_stops(
    router_endpoint: str, bus: Bus
) -> None:
    states: list[RobotState] = []
    pub = bus.publisher(CMD_JOINTS)

    def answer(state: RobotState) -> None:
        states.append(state)
        if state.tick < 100:  # then go silent
            pub.put(JointCommand(tick=state.tick, joint_pos_rad=STAND))

    bus.subscribe(STATE, answer)
    bus.declare_alive("gait")
    sim = Sim(router_endpoint, bus.robot, "services=[gait]", "lockstep.reply_timeout_s=1.0")
    try:
        assert sim.wait() == 1
    finally:
        sim.stop()
    assert "no reply for tick 100 from gait (cmd/joints)" in sim.log()
    ticks = sorted({s.tick for s in states})
    assert ticks == list(range(101))
    assert all(s.joint_cmd_age_ticks == 0 for s in states if 1 <= s.tick <= 100)


def test_lockstep_startup_names_the_missing_service(router_endpoint: str, bus: Bus) -> None:
    sim = Sim(router_endpoint, bus.robot, "services=[gait, mpc]", "lockstep.startup_timeout_s=1.0")
    try:
        assert sim.wait() == 1
    finally:
        sim.stop()
    assert "gait, mpc not alive after 1.0 s" in sim.log()


def test_realtime_survives_bad_input_counts_it_and_serves_push_and_reset(
    router_endpoint: str, bus: Bus
) -> None:
    latest = bus.latest(STATE)
    health = bus.latest(HEALTH, service="sim")
    sim = Sim(router_endpoint, bus.robot, "lockstep.enabled=false")
    try:
        assert wait_until(lambda: latest.get() is not None, 60.0), sim.log()
        joints_key, thrust_key = CMD_JOINTS.key(bus.robot), CMD_THRUST.key(bus.robot)
        tick = latest.get().tick  # type: ignore[union-attr]
        bad_q = (0.0, 0.6981, 3.0, *STAND[3:])
        bus.put_raw(joints_key, b"{not json")
        bus.put_raw(joints_key, b'{"tick": 1, "joint_pos_rad": [1e999' + b", 0" * 11 + b"]}")
        bus.put_raw(joints_key, b'{"tick": 1, "joint_pos_rad": [0.0, 0.1]}')
        bus.put_raw(joints_key, msgspec.json.encode(JointCommand(tick=tick, joint_pos_rad=bad_q)))
        bus.put_raw(
            thrust_key, b'{"tick": 0, "thrust_n": [50, 0, 0, 0], "prop_speed_rad_s": [1, 0, 0, 0]}'
        )
        expected = {
            "cmd/joints:decode",
            "cmd/joints:nonfinite",
            "cmd/joints:length",
            "cmd/joints:out_of_range",
            "cmd/thrust:out_of_range",
        }

        def counted() -> bool:
            h = health.get()
            return h is not None and expected <= set(h.drops)

        assert wait_until(counted, 10.0), (health.get(), sim.log())
        assert sim.child.proc.poll() is None  # still running

        tick = latest.get().tick  # type: ignore[union-attr]
        bus.publisher(CMD_JOINTS).put(JointCommand(tick=tick, joint_pos_rad=STAND))
        assert wait_until(lambda: latest.get().joint_cmd_age_ticks >= 0, 5.0)  # type: ignore[union-attr]

        refused = bus.request(PUSH_REQUEST, Push(force_world_n=(0.0, 100.0, 0.0), duration_s=0.5))
        assert not refused.accepted and "above the limit" in refused.reason
        accepted = bus.request(PUSH_REQUEST, Push(force_world_n=(0.0, 15.0, 0.0), duration_s=0.2))
        assert accepted.accepted, accepted.reason
        assert wait_until(lambda: latest.get().push_force_world_n[1] == 15.0, 5.0)  # type: ignore[union-attr]

        reply = bus.request(RESET, ResetRequest(seed=2, base_xy_offset_m=(0.5, 0.0)), 10.0)
        assert reply.ok and reply.tick == 0
        assert wait_until(lambda: latest.get().base_pos_m[0] > 0.4, 5.0)  # type: ignore[union-attr]
        h: Health | None = health.get()
        assert h is not None and h.status in ("ok", "degraded") and "rtf" in h.extra
    finally:
        sim.stop()
    assert sim.child.proc.returncode == 0, sim.log()


def test_realtime_keeps_up_with_the_wall_clock(router_endpoint: str, bus: Bus) -> None:
    ticks: list[tuple[float, int]] = []
    lock = threading.Lock()

    def on_state(s: RobotState) -> None:
        with lock:
            ticks.append((time.monotonic(), s.tick))

    bus.subscribe(STATE, on_state)
    sim = Sim(router_endpoint, bus.robot, "lockstep.enabled=false")
    try:
        assert wait_until(lambda: len(ticks) > 0, 60.0), sim.log()
        time.sleep(2.0)
    finally:
        sim.stop()
    with lock:
        (t0, k0), (t1, k1) = ticks[0], ticks[-1]
    rate_hz = (k1 - k0) / (t1 - t0)
    assert rate_hz < 1.05 * 500  # never faster than the wall clock
    assert rate_hz > 0.5 * 500  # and keeping up, even on a loaded 2-core machine


def test_realtime_stalls_are_deadline_misses_and_make_health_degraded(
    router_endpoint: str, bus: Bus
) -> None:
    """The sim stopped (SIGSTOP) for 300 ms, three times: late and skipped ticks are counted,
    and while they are above sim.deadline.max_miss_rate over the window, Health says degraded."""
    health: list[Health] = []
    lock = threading.Lock()

    def on_health(h: Health) -> None:
        with lock:
            health.append(h)

    bus.subscribe(HEALTH, on_health, service="sim")
    sim = Sim(router_endpoint, bus.robot, "lockstep.enabled=false")
    try:
        assert wait_until(lambda: bool(health), 60.0), sim.log()
        pid = sim.child.proc.pid
        for _ in range(3):
            os.kill(pid, signal.SIGSTOP)
            time.sleep(0.3)
            os.kill(pid, signal.SIGCONT)
            time.sleep(0.2)

        def degraded() -> bool:
            with lock:
                return any(
                    h.status == "degraded" and h.detail.startswith("deadline misses")
                    for h in health
                )

        assert wait_until(degraded, 10.0), (health[-3:], sim.log())
        with lock:
            last = health[-1]
        assert last.extra["overruns"] + last.extra["skipped_ticks"] > 0
        assert "deadline_miss_rate" in last.extra and "joint_cmd_age_max_ticks" in last.extra
    finally:
        sim.stop()
    assert sim.child.proc.returncode == 0, sim.log()


def test_lockstep_reset_restarts_the_episode_at_tick_0(router_endpoint: str, bus: Bus) -> None:
    ticks: list[int] = []
    bus.subscribe(STATE, lambda s: ticks.append(s.tick))
    sim = Sim(router_endpoint, bus.robot, "services=[probe]", "scenario.duration_s=2.0")
    try:
        assert wait_until(lambda: "sim" in bus.alive_services(0.3), 60.0), sim.log()
        bus.declare_alive("probe")
        assert wait_until(lambda: bool(ticks) and ticks[-1] >= 100, 30.0), sim.log()
        reply = bus.request(RESET, ResetRequest(seed=5), 10.0)
        assert reply.ok and reply.tick == 0
        assert sim.wait() == 0, sim.log()
    finally:
        sim.stop()
    restart = ticks.index(0, 1)
    assert ticks[restart - 1] >= 100
    assert ticks[restart:] == list(range(1001))  # a full episode after the reset


def test_lockstep_applies_gait_and_mpc_commands_on_their_schedule(
    router_endpoint: str, bus: Bus
) -> None:
    """This test plays gait (every tick) and mpc (every 5 ticks: 5 N on the left props)."""
    states: list[RobotState] = []
    joints, thrust = bus.publisher(CMD_JOINTS), bus.publisher(CMD_THRUST)
    speed = (5.0 / 5.4713e-5) ** 0.5

    def answer(state: RobotState) -> None:
        states.append(state)
        joints.put(JointCommand(tick=state.tick, joint_pos_rad=STAND))
        if state.tick % 5 == 0:
            thrust.put(
                ThrustCommand(
                    tick=state.tick,
                    thrust_n=(5.0, 0.0, 5.0, 0.0),
                    prop_speed_rad_s=(speed, 0.0, speed, 0.0),
                )
            )

    bus.subscribe(STATE, answer)
    mpc_rate: list[RobotState] = []
    bus.subscribe(STATE_MPC, mpc_rate.append)
    bus.declare_alive("gait")
    bus.declare_alive("mpc")
    sim = Sim(router_endpoint, bus.robot, "services=[gait, mpc]", "scenario.duration_s=0.5")
    try:
        assert sim.wait() == 0, sim.log()
    finally:
        sim.stop()
    by_tick = {s.tick: s for s in states}
    assert sorted(by_tick) == list(range(251))
    assert sorted({s.tick for s in mpc_rate}) == list(range(0, 251, 5))  # the MPC's ticks only
    assert all(s == by_tick[s.tick] for s in mpc_rate)  # the same states
    assert [by_tick[k].thrust_cmd_age_ticks for k in range(1, 11)] == [0, 1, 2, 3, 4] * 2
    last = by_tick[250]
    assert last.thrust_n[0] > 4.0 and last.thrust_n[1] == 0.0  # the lag, then ~5 N
    assert last.joint_cmd_age_ticks == 0
