"""The real drivers (dynamixel-sdk, pymavlink) against the emulators on a real pty and UDP.

The emulators run as threads of the test process here, so each test can inject faults and look
into the emulated devices; replies get a generous timeout for the shared interpreter.
"""

from __future__ import annotations

import socket
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from services.hardware import dxl_table as tbl
from services.hardware.emulators.dxl_bus import DxlBusEmulator
from services.hardware.emulators.dxl_servo import ServoModel
from services.hardware.emulators.mavlink_fc import FcEmulator
from services.hardware.fc_driver import MavlinkFc
from services.hardware.frames import FcFrames
from services.hardware.interfaces import DeviceError
from services.hardware.servo_driver import ServoDriver
from services.hardware.units import EscMap, JointMap
from shared.config.hardware import (
    Calibration,
    EmulatorConfig,
    FlightControllerConfig,
    JointCalibration,
    ServoBusConfig,
    ServoConfig,
)
from shared.config.robot import ThrusterParams
from shared.launcher import wait_until
from shared.layout import JOINT_NAMES

pytestmark = pytest.mark.integration
LOWER, UPPER = np.array([-0.8, -1.2, -2.6] * 4), np.array([0.8, 1.8, 0.0] * 4)
STAND = np.array([0.0, 0.6981, -1.0530] * 4)
MARGIN_MS = 100.0  # the emulator shares this interpreter and a loaded machine
CAL = Calibration(
    joints={
        name: JointCalibration(zero_offset_ticks=2048 + 37 * i, direction=(-1, 1)[i % 2])
        for i, name in enumerate(JOINT_NAMES)
    }
)
# Two buses: the left legs and the right legs, IDs 11..22.
SERVO_CFG = ServoConfig(
    ids=tuple(range(11, 23)),
    buses=(
        ServoBusConfig(port="a", joints=tuple(n for n in JOINT_NAMES if n[1] == "L")),
        ServoBusConfig(port="b", joints=tuple(n for n in JOINT_NAMES if n[1] == "R")),
    ),
)
JM = JointMap.from_calibration(CAL, SERVO_CFG.torque_constant_nm_per_a)


class Bench:
    """Two emulated buses and a driver on them."""

    def __init__(self, tmp: Path, model_number: int = 1100, write: bool = True) -> None:
        tmp.mkdir(parents=True, exist_ok=True)
        start = JM.position_ticks(STAND)
        index = {n: i for i, n in enumerate(JOINT_NAMES)}
        self.servos: dict[str, ServoModel] = {}
        self.buses = []
        for k, bus in enumerate(SERVO_CFG.buses):
            models = []
            for name in bus.joints:
                j = index[name]
                servo = ServoModel(SERVO_CFG.ids[j], model_number, int(start[j]), 0.2, 4000.0)
                self.servos[name] = servo
                models.append(servo)
            self.buses.append(DxlBusEmulator(models, tmp / f"dxl{k}").start())
        self.driver = ServoDriver(
            SERVO_CFG,
            [b.port for b in self.buses],
            JM,
            (LOWER, UPPER),
            write=write,
            reply_margin_ms=MARGIN_MS,
        )

    def close(self) -> None:
        self.driver.close()
        for bus in self.buses:
            bus.close()


@pytest.fixture
def bench(tmp_path: Path) -> Iterator[Bench]:
    b = Bench(tmp_path)
    b.driver.connect()
    yield b
    b.close()


def test_connect_configures_every_servo_without_moving_it(bench: Bench) -> None:
    for j, name in enumerate(JOINT_NAMES):
        s = bench.servos[name]
        assert s.get(tbl.OPERATING_MODE) == tbl.OPERATING_MODE_POSITION
        assert s.get(tbl.RETURN_DELAY_TIME) == 0
        # The servo's own limits: the URDF's, rounded inwards to whole pulses.
        ticks = (
            np.full(12, s.get(tbl.MIN_POSITION_LIMIT)),
            np.full(12, s.get(tbl.MAX_POSITION_LIMIT)),
        )
        q_lo, q_hi = sorted(float(JM.position_rad(t)[j]) for t in ticks)
        res = float(JM.tick_resolution_rad()[j])
        assert LOWER[j] <= q_lo < LOWER[j] + res and UPPER[j] - res < q_hi <= UPPER[j]
        assert s.get(tbl.POSITION_P_GAIN) == 800
        assert s.get(tbl.GOAL_POSITION) == s.get(tbl.PRESENT_POSITION)
    reading = bench.driver.read()
    assert reading.fresh.all()
    assert reading.position_rad == pytest.approx(STAND, abs=JM.tick_resolution_rad().max())


def test_goals_reach_the_servos_in_pulses_and_come_back_in_radians(bench: Bench) -> None:
    bench.driver.set_torque(True)
    assert all(s.torque_on for s in bench.servos.values())
    goal = STAND + np.linspace(-0.3, 0.3, 12)
    sent = bench.driver.write(goal)
    assert sent == pytest.approx(goal, abs=0.5 * JM.tick_resolution_rad().max())
    want = JM.position_ticks(goal)
    assert wait_until(
        lambda: [bench.servos[n].get(tbl.GOAL_POSITION) for n in JOINT_NAMES] == want.tolist(), 5.0
    )
    positions, velocities = [], []
    deadline = time.monotonic() + 5.0
    while time.monotonic() < deadline:
        r = bench.driver.read()
        positions.append(r.position_rad)
        velocities.append(r.velocity_rad_s)
        if np.allclose(r.position_rad, goal, atol=0.002):
            break
        time.sleep(0.005)
    assert positions[-1] == pytest.approx(goal, abs=0.002)
    # Direction and scale of velocity: the fastest sample of each joint agrees in sign with
    # the motion (the emulated servos lag with a 0.2 s time constant: many samples per move).
    moved = positions[-1] - positions[0]
    vel = np.array(velocities)
    fastest = vel[np.argmax(np.abs(vel), axis=0), np.arange(12)]
    big = np.abs(moved) > 0.05
    assert big.sum() >= 8
    assert (np.sign(fastest[big]) == np.sign(moved[big])).all()
    assert (np.abs(fastest[big]) < 3.0 * np.abs(moved[big]) / 0.2).all()


def test_limits_are_enforced_by_the_driver_too(bench: Bench) -> None:
    sent = bench.driver.write(np.full(12, 5.0))
    assert (sent <= UPPER).all() and (sent >= LOWER).all()
    sent = bench.driver.write(np.full(12, -5.0))
    assert (sent <= UPPER).all() and (sent >= LOWER).all()


def test_a_corrupted_reply_is_counted_and_the_next_read_is_whole(bench: Bench) -> None:
    bench.buses[1].corrupt_next(1)
    r = bench.driver.read()
    assert r.fresh.sum() == 11
    gauges = bench.driver.gauges()
    assert sum(v for k, v in gauges.items() if k.endswith(".corrupt")) == 1
    assert bench.driver.read().fresh.all()


def test_a_silent_servo_times_out_per_joint_and_recovers(bench: Bench) -> None:
    sid = SERVO_CFG.ids[JOINT_NAMES.index("RR_knee")]
    bench.buses[1].silence(sid)
    for _ in range(3):
        r = bench.driver.read()
    j = JOINT_NAMES.index("RR_knee")
    assert not r.fresh[j] and r.fresh.sum() == 11 and r.age_s[j] > 0.0
    assert bench.driver.gauges()["servo.RR_knee.timeouts"] == 3  # one per tick: no retries
    bench.buses[1].silence(sid, False)
    assert bench.driver.read().fresh.all()


def test_an_unplugged_adapter_makes_its_joints_stale_and_is_reopened(bench: Bench) -> None:
    old = bench.buses[1]
    servos = list(old.servos.values())
    old.close()  # the pty goes away: reads on that port fail with an I/O error
    for _ in range(3):
        r = bench.driver.read()
        bench.driver.write(STAND)
    right = [j for j, n in enumerate(JOINT_NAMES) if n[1] == "R"]
    assert not r.fresh[right].any() and r.fresh.sum() == 6
    assert bench.driver.gauges()["servo.io_errors"] >= 1
    assert old.link is not None
    bench.buses[1] = DxlBusEmulator(servos, old.link).start()  # plugged back in
    assert wait_until(lambda: bool(bench.driver.read().fresh.all()), 5.0, period_s=0.2)


def test_a_hardware_error_is_reported_per_joint(bench: Bench) -> None:
    servo = bench.servos["FL_hip_sagittal"]
    with bench.buses[0].lock:
        servo.set_hardware_error(tbl.HW_OVERLOAD)
    r = bench.driver.read()
    assert r.hw_error[JOINT_NAMES.index("FL_hip_sagittal")] == tbl.HW_OVERLOAD
    assert r.hw_error.sum() == tbl.HW_OVERLOAD and not servo.torque_on


def test_a_wrong_model_or_a_missing_servo_stops_the_start(tmp_path: Path) -> None:
    wrong = Bench(tmp_path / "w", model_number=1120)
    with pytest.raises(DeviceError, match=r"FL_hip_frontal \(id 11\): model number 1120"):
        wrong.driver.connect()
    wrong.close()
    missing = Bench(tmp_path / "m")
    missing.buses[1].silence(SERVO_CFG.ids[JOINT_NAMES.index("FR_knee")])
    with pytest.raises(DeviceError, match=r"FR_knee.*no answer to ping"):
        missing.driver.connect()
    missing.close()


def test_dry_run_writes_nothing(tmp_path: Path) -> None:
    b = Bench(tmp_path, write=False)
    try:
        b.driver.connect()
        b.driver.set_torque(True)
        for _ in range(5):
            b.driver.read()
            b.driver.write(STAND + 0.2)
        for bus in b.buses:
            assert bus.counts["inst_0x03"] == 0 and bus.counts["inst_0x83"] == 0  # WRITE, SYNC
            assert bus.counts["inst_0x82"] == 5  # one sync read per read()
        assert not any(s.torque_on for s in b.servos.values())
        assert b.driver.suppressed_writes > 0
    finally:
        b.close()


def test_a_joint_range_across_the_encoder_wrap_is_refused() -> None:
    joints = dict(CAL.joints)
    joints["RL_knee"] = JointCalibration(zero_offset_ticks=300)
    jm = JointMap.from_calibration(Calibration(joints=joints), 2.4)
    with pytest.raises(DeviceError, match="RL_knee"):
        ServoDriver(SERVO_CFG, ["a", "b"], jm, (LOWER, UPPER))


# -- flight controller --------------------------------------------------------------------

THRUSTER = ThrusterParams(
    f_max_n=29.4,
    v_max_rad_s=733.04,
    c_f_n_s2_per_rad2=29.4 / 733.04**2,
    time_constant_s=0.05,
    c_tau_m=0.016,
    spin_direction=(1, -1, -1, 1),
)


def _udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class FcBench:
    def __init__(self, write: bool = True) -> None:
        port = _udp_port()
        self.cfg = FlightControllerConfig(
            url=f"udpin:127.0.0.1:{port}", esc_channels=(3, 1, 4, 2), outputs_hz=200.0
        )
        emu_cfg = EmulatorConfig(attitude_rpy_rad=(0.1, -0.05, 0.0), wobble_rad=0.0)
        self.emu = FcEmulator(
            f"udpout:127.0.0.1:{port}", emu_cfg, esc_channels=(3, 1, 4, 2), stop_us=1000
        ).start()
        self.fc = MavlinkFc(self.cfg, 1000, write=write)
        self.fc.connect(5.0)

    def close(self) -> None:
        self.fc.close()
        self.emu.close()


@pytest.fixture
def fcb() -> Iterator[FcBench]:
    b = FcBench()
    yield b
    b.close()


def test_attitude_arrives_in_the_stack_frames(fcb: FcBench) -> None:
    # ATTITUDE and the IMU stream arrive independently: wait for both (a fresh clone once saw
    # the attitude first, with no IMU sample yet)
    assert wait_until(
        lambda: (s := fcb.fc.snapshot()).attitude_age_s < 0.05 and s.acc_m_s2 is not None, 5.0
    )
    snap = fcb.fc.snapshot()
    rpy, omega = FcFrames((0, 0, 0)).body_attitude(snap.rpy_rad, snap.rates_rad_s)
    assert rpy == pytest.approx([0.1, -0.05, 0.0], abs=1e-6)
    assert omega == pytest.approx([0.0, 0.0, 0.0], abs=1e-6)
    assert snap.acc_m_s2 is not None and np.linalg.norm(snap.acc_m_s2) == pytest.approx(9.8, 0.01)
    # our stream request (the emulator may have streamed at its default before it arrived)
    assert wait_until(lambda: fcb.emu.period_s["ATTITUDE"] == pytest.approx(1 / 250), 5.0), (
        fcb.emu.period_s
    )


def test_arming_needs_the_fc_to_agree(fcb: FcBench) -> None:
    fcb.emu.refuse_arm = True
    ok, reason = fcb.fc.arm()
    assert not ok and "refused" in reason and not fcb.emu.armed
    fcb.emu.refuse_arm = False
    assert fcb.fc.arm() == (True, "")
    assert fcb.emu.armed and fcb.fc.snapshot().armed


def test_thrust_reaches_the_escs_in_pwm_and_is_echoed_on_the_right_channels(fcb: FcBench) -> None:
    esc = EscMap(Calibration(joints=CAL.joints).esc, THRUSTER)
    thrust = np.array([2.0, 5.0, 10.0, 20.0])
    pwm = esc.pwm_for_thrust(thrust)
    fcb.fc.send_outputs(pwm)  # disarmed: the FC keeps the motors stopped
    assert wait_until(lambda: fcb.emu.outputs == [1000] * 4 and fcb.emu.override[0] > 0, 2.0)
    assert fcb.fc.arm()[0]

    def echoed() -> bool:
        fcb.fc.send_outputs(pwm)
        out = fcb.fc.snapshot().outputs_us
        return out is not None and out.tolist() == pwm.tolist()

    assert wait_until(echoed, 3.0, period_s=0.01)
    assert fcb.emu.override[2] == pwm[0] and fcb.emu.override[0] == pwm[1]  # ch 3 = prop 0
    out = fcb.fc.snapshot().outputs_us
    assert out is not None
    assert esc.thrust_for_pwm(out) == pytest.approx(thrust, rel=0.01)
    fcb.fc.disarm()
    assert wait_until(lambda: not fcb.emu.armed and fcb.emu.outputs == [1000] * 4, 1.0)


def test_outputs_fall_to_stop_when_overrides_stop(fcb: FcBench) -> None:
    assert fcb.fc.arm()[0]
    fcb.fc.send_outputs(np.array([1500] * 4), force=True)
    assert wait_until(lambda: fcb.emu.outputs == [1500] * 4, 1.0)
    assert wait_until(lambda: fcb.emu.outputs == [1000] * 4, 2.0)  # override_timeout_s 0.5


def test_a_silent_fc_shows_as_stale_link(fcb: FcBench) -> None:
    fcb.emu.silence()
    time.sleep(0.3)
    snap = fcb.fc.snapshot()
    assert snap.attitude_age_s > 0.25 and snap.heartbeat_age_s > 0.25


def test_fc_dry_run_only_listens() -> None:
    b = FcBench(write=False)
    try:
        assert b.fc.arm()[0]  # "armed" logically, nothing sent
        b.fc.send_outputs(np.array([1500] * 4), force=True)
        b.fc.disarm()
        time.sleep(0.2)
        assert b.emu.counts == {} and not b.emu.armed
        assert b.fc.snapshot().attitude_age_s < 0.5
    finally:
        b.close()
