"""The hardware plant's tick against hand-written device fakes (the ServoBus / FC interfaces)."""

from __future__ import annotations

import functools

import msgspec
import numpy as np
import pytest

from services.hardware.interfaces import FcSnapshot, FloatArray, IntArray, JointReading
from services.hardware.plant import HardwarePlant
from shared.bus import DropCounter
from shared.config import StackConfig, load_stack
from shared.messages import EStop, JointCommand, ThrustCommand
from shared.robot import load_robot

STAND = (0.0, 0.6981, -1.0530) * 4
STOP = 1000


class FakeServos:
    """Servos that reach their goal within one tick; faults settable."""

    def __init__(self) -> None:
        self.q = np.array(STAND)
        self.age = np.zeros(12)
        self.hw_error = np.zeros(12, dtype=np.int64)
        self.goals: list[FloatArray] = []
        self.torque: list[bool] = []

    def read(self) -> JointReading:
        return JointReading(
            position_rad=self.q.copy(),
            velocity_rad_s=np.zeros(12),
            torque_nm=np.zeros(12),
            fresh=self.age == 0,
            age_s=self.age.copy(),
            hw_error=self.hw_error.copy(),
            bus_time_s=1e-4,
        )

    def write(self, goal_rad: FloatArray) -> FloatArray:
        self.goals.append(goal_rad.copy())
        self.q = goal_rad.copy()
        return goal_rad.copy()

    def set_torque(self, enabled: bool) -> None:
        self.torque.append(enabled)

    def gauges(self) -> dict[str, float]:
        return {}

    def close(self) -> None:
        pass


class FakeFc:
    """A flight controller whose link ages and arm state are set by the test."""

    def __init__(self) -> None:
        self.heartbeat_age_s = 0.1
        self.attitude_age_s = 0.001
        self.armed = False
        self.outputs: list[IntArray] = []
        self.disarms = 0

    def snapshot(self) -> FcSnapshot:
        return FcSnapshot(
            heartbeat_age_s=self.heartbeat_age_s,
            attitude_age_s=self.attitude_age_s,
            imu_age_s=0.001,
            outputs_age_s=np.inf,
            rpy_rad=np.array([0.05, 0.0, 0.3]),
            rates_rad_s=np.zeros(3),
            acc_m_s2=np.array([0.0, 0.0, -9.80665]),
            armed=self.armed,
            outputs_us=None,
        )

    def arm(self) -> tuple[bool, str]:
        self.armed = True
        return True, ""

    def disarm(self) -> None:
        self.armed = False
        self.disarms += 1

    def send_outputs(self, pwm_us: IntArray) -> IntArray:
        self.outputs.append(np.asarray(pwm_us).copy())
        return np.asarray(pwm_us).copy()

    def gauges(self) -> dict[str, float]:
        return {}

    def close(self) -> None:
        pass


@functools.cache
def cfg() -> StackConfig:
    return load_stack(["plant=hardware", "lockstep.enabled=false"])


def make() -> tuple[HardwarePlant, FakeServos, FakeFc, DropCounter]:
    model, params = load_robot(cfg())
    servos, fc, drops = FakeServos(), FakeFc(), DropCounter()
    plant = HardwarePlant(cfg(), params=params, model=model, servo=servos, fc=fc, drops=drops)
    return plant, servos, fc, drops


def arm(plant: HardwarePlant, tick: int) -> None:
    sup = plant.supervisor
    token = sup.begin_arm()
    assert plant.fc.arm()[0]
    assert sup.finish_arm(token, tick)


def thrust(tick: int, f: float = 10.0) -> ThrustCommand:
    c_f = 29.4 / 733.04**2
    return ThrustCommand(tick=tick, thrust_n=(f,) * 4, prop_speed_rad_s=((f / c_f) ** 0.5,) * 4)


def test_state_reports_the_devices_and_leaves_ground_truth_absent() -> None:
    plant, _servos, _fc, _ = make()
    state = plant.step(7)
    assert state.tick == 7 and state.t_s == pytest.approx(7 * 0.002)
    assert state.joint_pos_rad == pytest.approx(STAND)
    assert state.base_rpy_rad == pytest.approx([0.05, 0.0, 0.0])  # heading at start: yaw 0
    assert state.foot_contact is None and state.foot_force_world_n is None
    assert state.base_ang_acc_rad_s2 is None and state.push_force_world_n == (0.0, 0.0, 0.0)
    assert 0.4 < state.base_pos_m[2] < 0.5  # stand height from the feet
    msgspec.json.decode(msgspec.json.encode(state), type=type(state))  # a valid bus message


def test_thrust_commands_do_nothing_until_armed() -> None:
    plant, _servos, fc, _ = make()
    for tick in range(20):
        plant.inbox.on_thrust(thrust(tick), tick)
        state = plant.step(tick)
    assert all((o == STOP).all() for o in fc.outputs)
    assert state.thrust_n == (0.0,) * 4 and state.thrust_cmd_age_ticks == 0
    arm(plant, tick=20)
    for tick in range(20, 300):  # 0.56 s: 11 motor time constants
        plant.inbox.on_thrust(thrust(tick), tick)
        state = plant.step(tick)
    assert (fc.outputs[-1] > STOP).all()
    assert state.thrust_n == pytest.approx((10.0,) * 4, rel=0.1)  # ESC table + motor lag


def test_the_thrust_cap_for_first_runs_holds_whatever_the_mpc_asks() -> None:
    model, params = load_robot(cfg())
    capped = msgspec.structs.replace(
        cfg(),
        hardware=msgspec.structs.replace(
            cfg().hardware,
            safety=msgspec.structs.replace(cfg().hardware.safety, max_thrust_n=3.0),
        ),
    )
    fc = FakeFc()
    plant = HardwarePlant(
        capped, params=params, model=model, servo=FakeServos(), fc=fc, drops=DropCounter()
    )
    arm(plant, tick=0)
    for tick in range(300):
        plant.inbox.on_thrust(thrust(tick, f=20.0), tick)
        state = plant.step(tick)
    assert max(state.thrust_n) == pytest.approx(3.0, rel=0.02)


def test_estop_zeroes_thrust_and_takes_the_legs_to_the_estop_pose_rate_limited() -> None:
    plant, servos, fc, drops = make()
    sup = plant.supervisor
    arm(plant, tick=0)
    target = np.array(STAND) + 0.2
    for tick in range(10):
        plant.inbox.on_joints(JointCommand(tick=tick, joint_pos_rad=tuple(target)), tick)
        plant.inbox.on_thrust(thrust(tick), tick)
        plant.step(tick)
    before = servos.goals[-1].copy()
    # What the service's e-stop handler does, then one tick:
    plant.inbox.on_estop(EStop(engaged=True, reason="test"))
    sup.disarm("e-stop")
    fc.disarm()
    state = plant.step(10)
    assert state.estop and (fc.outputs[-1] == STOP).all() and not sup.armed
    assert np.abs(servos.goals[-1] - before).max() <= sup.max_step_rad + 1e-12  # no jump
    for tick in range(11, 11 + 1000):  # 2 s: the controllers are ignored meanwhile
        plant.inbox.on_joints(JointCommand(tick=tick, joint_pos_rad=tuple(target)), tick)
        plant.inbox.on_thrust(thrust(tick), tick)
        state = plant.step(tick)
        assert (fc.outputs[-1] == STOP).all()
    assert state.estop and servos.goals[-1] == pytest.approx(plant.inbox.estop_rad)
    assert drops.snapshot()["cmd/joints:estop"] == 1000


def test_an_estop_before_any_joint_command_holds_the_pose_the_legs_woke_up_in() -> None:
    model, params = load_robot(cfg())
    servos = FakeServos()
    servos.q = np.array(STAND) + 0.1
    plant = HardwarePlant(
        cfg(), params=params, model=model, servo=servos, fc=FakeFc(), drops=DropCounter()
    )
    plant.inbox.on_estop(EStop(engaged=True, reason="test"))
    for tick in range(300):
        state = plant.step(tick)
    assert state.estop and servos.goals[-1] == pytest.approx(np.array(STAND) + 0.1)


@pytest.mark.parametrize(
    ("fault", "words"),
    [
        ("fc_heartbeat", "flight controller link lost"),
        ("fc_attitude", "attitude stale"),
        ("servo_link", "servo link lost: FR_knee"),
        ("servo_hw", "servo hardware error: RL_hip_frontal"),
    ],
)
def test_a_device_fault_zeroes_thrust_disarms_and_is_reported(fault: str, words: str) -> None:
    plant, servos, fc, _ = make()
    arm(plant, tick=0)
    plant.inbox.on_thrust(thrust(0), 0)
    plant.step(0)
    assert (fc.outputs[-1] > STOP).all()
    if fault == "fc_heartbeat":
        fc.heartbeat_age_s = 5.0
    elif fault == "fc_attitude":
        fc.attitude_age_s = 0.5
    elif fault == "servo_link":
        servos.age[5] = 1.0
    else:
        servos.hw_error[6] = 0x20
    plant.inbox.on_thrust(thrust(1), 1)
    plant.step(1)
    assert (fc.outputs[-1] == STOP).all()
    assert not plant.supervisor.armed
    assert any(words in f for f in plant.faults)
    assert plant.supervisor.why_not_arm(plant.faults, False).startswith("fault")


def test_the_fc_disarming_itself_disarms_the_plant() -> None:
    plant, _servos, fc, _ = make()
    arm(plant, tick=0)
    fc.armed = False  # e.g. an FC failsafe; its next heartbeat says so
    fc.heartbeat_age_s = 0.01
    plant.step(100)
    assert not plant.supervisor.armed and "disarmed itself" in plant.supervisor.reason


def test_joint_commands_outside_the_urdf_are_refused_and_goals_stay_inside() -> None:
    plant, servos, _fc, drops = make()
    bad = list(STAND)
    bad[2] = 1.0  # knee limit is 0
    plant.inbox.on_joints(JointCommand(tick=0, joint_pos_rad=tuple(bad)), 0)
    assert drops.snapshot() == {"cmd/joints:out_of_range": 1}
    edge = list(STAND)
    edge[2] = 0.0  # at the URDF limit: accepted, but the goal stays the margin inside
    for tick in range(1, 600):
        plant.inbox.on_joints(JointCommand(tick=tick, joint_pos_rad=tuple(edge)), tick)
        plant.step(tick)
    assert servos.goals[-1][2] == pytest.approx(-0.02)


def test_no_joint_command_holds_the_measured_start_pose() -> None:
    plant, servos, _fc, _ = make()
    for tick in range(100):
        state = plant.step(tick)
    assert servos.goals[-1] == pytest.approx(STAND)
    assert state.joint_cmd_age_ticks == -1
