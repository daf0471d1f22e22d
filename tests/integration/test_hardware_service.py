"""The hardware service as a real process against the emulators as a real process.

One rig for the module (router from conftest, emulators with a fault-injection stdin and an
event log, the hardware service pointed at them); every test leaves it disarmed, e-stop
released and fault-free, and the last one stops it with SIGTERM.
"""

from __future__ import annotations

import json
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from shared.bus import Bus
from shared.config.zenoh import ZenohConfig
from shared.launcher import ProcessGroup, wait_until
from shared.layout import JOINT_NAMES
from shared.messages import (
    ArmReply,
    ArmRequest,
    EStop,
    Health,
    Push,
    ResetRequest,
    RobotState,
    ThrustCommand,
)
from shared.topics import ARM, CMD_THRUST, HEALTH, PUSH_REQUEST, RESET, STATE, estop_topic

pytestmark = pytest.mark.integration
ROBOT = "hwsvc"
STAND = (0.0, 0.6981, -1.0530) * 4
SETTLE_S = 0.5
C_F = 29.4 / 733.04**2


def _udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Rig:
    """Emulators + hardware service + a test session on the module's router."""

    def __init__(self, endpoint: str, tmp: Path, *extra: str) -> None:
        self.endpoint = endpoint
        link = tmp / f"thrustwalk-{ROBOT}-dxl0"
        self.events_path = tmp / "events.jsonl"
        joints = ", ".join(JOINT_NAMES)
        sets = [
            f"zenoh.router_endpoint={endpoint}",
            f"robot={ROBOT}",
            "plant=hardware",
            "lockstep.enabled=false",
            f"hardware.fc.url=udpin:127.0.0.1:{_udp_port()}",
            f"hardware.servo.buses=[{{port: {link}, joints: [{joints}]}}]",
            "hardware.servo.reply_margin_ms=25",
            # A loaded test machine stalls processes for tens of ms: wider fault windows.
            "hardware.servo.read_timeout_s=0.3",
            "hardware.fc.attitude_timeout_s=0.3",
            "hardware.calibration.calibrated=true",  # the emulators use the same placeholder
            f"hardware.emulator.link_dir={tmp}",
            "hardware.emulator.attitude_rpy_rad=[0.1, -0.05, 0.0]",
            "hardware.emulator.wobble_rad=0.0",
            f"hardware.safety.shutdown_settle_s={SETTLE_S}",
            *extra,
        ]
        argv = [a for s in sets for a in ("--set", s)]
        self.states: list[RobotState] = []
        self.health: dict[str, Health] = {}
        self._lock = threading.Lock()
        self.thrust_n = 0.0
        self._sent_tick = -5
        self._open_bus()  # the test's session first, then the processes (as the sim tests do)
        self.emu_log = (tmp / "emulators.log").open("w")
        self.emu = subprocess.Popen(
            [
                *(sys.executable, "-m", "services.hardware.emulators", *argv),
                *("--control-stdin", "--events", str(self.events_path)),
            ],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=self.emu_log,
            text=True,
        )
        assert self.emu.stdout is not None
        assert self.emu.stdout.readline().startswith("READY")
        self.group = ProcessGroup(out=None)
        self.hw = self.group.start_service("hardware", argv)

    def _open_bus(self) -> None:
        self.bus_cm = Bus.open(ZenohConfig(router_endpoint=self.endpoint), ROBOT)
        self.bus = self.bus_cm.__enter__()
        self.bus.subscribe(STATE, self._on_state)
        self.bus.subscribe(HEALTH, lambda h: self.health.__setitem__(h.service, h), service="*")
        self._pub = self.bus.publisher(CMD_THRUST)
        self._estop = {e: self.bus.publisher(estop_topic(e)) for e in (True, False)}

    def reconnect(self) -> None:
        """A new test session: once in a while two peers never find each other (see report)."""
        self.bus_cm.__exit__(None, None, None)
        self._open_bus()

    def wait_up(self) -> bool:
        """States arriving (one session retry), and the service still running."""

        def flowing(timeout_s: float) -> bool:
            return wait_until(
                lambda: len(self.states) > 50 or self.hw.proc.poll() is not None, timeout_s
            )

        if not flowing(20.0) and self.hw.proc.poll() is None:
            self.reconnect()
            flowing(40.0)
        return len(self.states) > 50 and self.hw.proc.poll() is None

    def _on_state(self, s: RobotState) -> None:
        with self._lock:
            self.states.append(s)
        if self.thrust_n > 0 and s.tick >= self._sent_tick + 5:  # an MPC stand-in at 100 Hz
            self._sent_tick = s.tick
            f = (self.thrust_n,) * 4
            v = ((self.thrust_n / C_F) ** 0.5,) * 4
            self._pub.put(ThrustCommand(tick=s.tick, thrust_n=f, prop_speed_rad_s=v))

    def latest(self) -> RobotState:
        with self._lock:
            return self.states[-1]

    def since(self, t_index: int) -> list[RobotState]:
        with self._lock:
            return self.states[t_index:]

    def inject(self, line: str) -> str:
        assert self.emu.stdin is not None and self.emu.stdout is not None
        self.emu.stdin.write(line + "\n")
        self.emu.stdin.flush()
        answer = self.emu.stdout.readline().strip()
        assert answer.startswith("OK "), answer
        return answer.removeprefix("OK ")

    def events(self) -> list[dict[str, Any]]:
        return [json.loads(x) for x in self.events_path.read_text().splitlines() if x]

    def arm(self, want: bool = True) -> ArmReply:
        return self.bus.request(ARM, ArmRequest(arm=want, reason="test"), 3.0)

    def estop(self, engaged: bool) -> float:
        t = time.monotonic()
        self._estop[engaged].put(EStop(engaged=engaged, reason="test"))
        return t

    def status(self) -> tuple[str, str]:
        h = self.health.get("hardware")
        return (h.status, h.detail) if h is not None else ("", "")

    def log(self) -> str:
        return "\n".join(self.hw.tail)

    def close(self) -> None:
        self.bus_cm.__exit__(None, None, None)
        self.group.stop()
        if self.emu.poll() is None:
            self.emu.terminate()
            self.emu.wait(10.0)
        self.emu_log.close()


@pytest.fixture(scope="module")
def rig(router_endpoint: str, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Rig]:
    r = Rig(router_endpoint, tmp_path_factory.mktemp("hw"))
    try:
        assert r.wait_up(), (r.log(), len(r.states), r.health)
        yield r
    finally:
        r.close()


def test_state_at_the_control_rate_with_the_emulated_angles_and_attitude(rig: Rig) -> None:
    first = rig.latest()
    t0, n0 = time.monotonic(), len(rig.states)
    time.sleep(2.0)
    last, t1, n1 = rig.latest(), time.monotonic(), len(rig.states)
    tick_hz = (last.tick - first.tick) / (t1 - t0)
    published_hz = (n1 - n0) / (t1 - t0)
    print(f"hardware over emulators: ticks {tick_hz:.0f}/s, states published {published_hz:.0f}/s")
    assert 0.9 * 500 < tick_hz < 1.1 * 500  # the tick follows the wall clock
    assert published_hz > 0.1 * 500  # ticks a loaded machine cannot run are skipped, not late
    assert last.joint_pos_rad == pytest.approx(STAND, abs=0.003)
    assert last.base_rpy_rad == pytest.approx((0.1, -0.05, 0.0), abs=1e-4)
    assert last.foot_contact is None and last.foot_force_world_n is None
    assert last.base_ang_acc_rad_s2 is None
    assert last.thrust_n == (0.0,) * 4
    assert wait_until(lambda: rig.status()[0] == "ok", 5.0), rig.status()
    assert rig.status()[1] == "disarmed (not armed yet)"


def test_pushes_and_resets_are_refused(rig: Rig) -> None:
    ack = rig.bus.request(PUSH_REQUEST, Push(force_world_n=(0, 15, 0), duration_s=0.5, push_id="p"))
    assert not ack.accepted and ack.reason == "no pushes on hardware" and ack.push_id == "p"
    reply = rig.bus.request(RESET, ResetRequest())
    assert not reply.ok and "cannot be reset" in reply.reason


def _thrust_up(rig: Rig) -> bool:
    return wait_until(lambda: min(rig.latest().thrust_n) > 5.0, 10.0)


def test_thrust_needs_an_explicit_arm_and_the_estop_disarms_within_a_tick(rig: Rig) -> None:
    rig.thrust_n = 8.0
    time.sleep(0.5)
    assert max(rig.latest().thrust_n) == 0.0  # commands arrive, nothing spins
    assert rig.latest().thrust_cmd_age_ticks >= 0
    assert not [e for e in rig.events() if e["kind"] == "armed"]
    reply = rig.arm()
    assert reply.accepted and reply.armed, reply
    assert _thrust_up(rig), (rig.latest(), rig.status(), rig.health["hardware"].extra)
    n = len(rig.states)
    t_pub = rig.estop(True)
    assert wait_until(
        lambda: any(e["kind"] == "armed" and e["detail"] == "0" for e in rig.events()), 2.0
    )
    disarm = next(e for e in rig.events() if e["kind"] == "armed" and e["detail"] == "0")
    stop = [e for e in rig.events() if e["kind"] == "outputs" and e["t"] >= t_pub]
    latency = disarm["t"] - t_pub
    print(f"e-stop publish -> FC disarmed: {latency * 1e3:.1f} ms")
    assert stop and stop[0]["detail"] == "1000,1000,1000,1000"
    assert latency < 0.25  # bus delivery + the handler (which does not wait for a tick)
    after = [s for s in rig.since(n) if s.estop]
    assert after and all(s.thrust_cmd_age_ticks == -1 for s in after)
    assert wait_until(lambda: max(rig.latest().thrust_n) < 0.5, 2.0)
    refused = rig.arm()
    assert not refused.armed and "e-stop" in refused.reason
    rig.estop(False)
    rig.thrust_n = 0.0
    assert wait_until(lambda: not rig.latest().estop, 3.0)  # states, not 2 Hz Health: no race


@pytest.mark.parametrize(
    ("fault", "words"),
    [("silence fc", "flight controller"), ("silence servo 6", "servo link lost: FR_knee")],
)
def test_link_loss_of_either_device_zeroes_thrust_and_faults(
    rig: Rig, fault: str, words: str
) -> None:
    rig.thrust_n = 8.0
    assert rig.arm().armed
    assert _thrust_up(rig)
    t_fault = time.monotonic()
    rig.inject(f"{fault} on")
    assert wait_until(lambda: rig.status()[0] == "fault", 5.0), rig.status()
    assert words in rig.status()[1]
    assert wait_until(lambda: max(rig.latest().thrust_n) < 0.5, 3.0)
    stops = [e for e in rig.events() if e["kind"] == "outputs" and e["t"] >= t_fault]
    assert stops and stops[0]["detail"] == "1000,1000,1000,1000"  # the FC was told to stop
    assert not rig.arm().armed
    rig.inject(f"{fault} off")
    assert wait_until(lambda: rig.status()[0] != "fault", 5.0), rig.status()
    assert "disarmed (fault" in rig.status()[1]  # latched: no thrust until a new arm
    assert max(rig.latest().thrust_n) < 0.5
    rig.thrust_n = 0.0


def test_a_corrupted_servo_reply_is_counted_and_survived(rig: Rig) -> None:
    def corrupt() -> float:
        h = rig.health["hardware"]
        return sum(v for k, v in h.extra.items() if k.endswith(".corrupt"))

    # a rig restarted by the test before has no Health yet (2 Hz)
    assert wait_until(lambda: "hardware" in rig.health, 5.0), rig.log()
    before, tick = corrupt(), rig.latest().tick
    rig.inject("corrupt 5")
    assert wait_until(lambda: corrupt() >= before + 5, 5.0)
    assert wait_until(lambda: rig.latest().tick > tick + 250, 5.0)  # the loop went on
    assert rig.status()[0] == "ok"


def test_the_arm_command_line(rig: Rig) -> None:
    sets = [
        "--set",
        f"zenoh.router_endpoint={rig.endpoint}",
        "--set",
        f"robot={ROBOT}",
        "--timeout",
        "15",
    ]
    run = [sys.executable, "-m", "thrustwalk.cli.main", "arm"]
    armed = subprocess.run([*run, "arm", *sets], capture_output=True, text=True, check=False)
    assert armed.returncode == 0 and armed.stdout.startswith("ARMED"), (armed.stderr, rig.log())
    off = subprocess.run([*run, "disarm", *sets], capture_output=True, text=True, check=False)
    assert off.returncode == 0 and off.stdout.startswith("disarmed"), (off.stderr, rig.log())


def test_sigterm_disarms_then_turns_the_torque_off_after_the_settle(rig: Rig) -> None:
    assert rig.arm().armed
    rig.hw.proc.send_signal(signal.SIGTERM)
    assert rig.hw.proc.wait(15.0) == 0, rig.log()
    events = rig.events()
    disarm = [e for e in events if e["kind"] == "armed" and e["detail"] == "0"][-1]
    torque_off = [e for e in events if e["kind"] == "torque_enable" and e["detail"] == "0"]
    assert len(torque_off) == 12
    first_off = min(e["t"] for e in torque_off)
    print(f"SIGTERM: disarmed, torque off {first_off - disarm['t']:.2f} s later")
    assert first_off - disarm["t"] >= 0.9 * SETTLE_S
    assert np.ptp([e["t"] for e in torque_off]) < 1.0
