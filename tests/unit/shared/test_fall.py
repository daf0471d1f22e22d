"""Fall detection (shared.fall) and the inbox's latched fault: thresholds, hold, latch until the
reset, thrust 0 and the joints held at the measured pose, every command refused and counted."""

from __future__ import annotations

from pathlib import Path

import msgspec
import numpy as np
import pytest

from shared.bus import DropCounter
from shared.config.robot import RobotParams, load_robot_params
from shared.config.sim import FallConfig, SafetyConfig
from shared.fall import FallDetector
from shared.inbox import CommandInbox, Verdict, plant_inbox, speed_for_thrust
from shared.messages import EStop, JointCommand, RobotState, ThrustCommand
from shared.robot import RobotModel
from thrustwalk.benchmarks.sample import sample_state
from thrustwalk.metrics import FALL_HEIGHT_FRACTION, FALL_TILT_RAD

CONFIGS = Path(__file__).resolve().parents[3] / "configs"
HZ = 500


@pytest.fixture(scope="module")
def params() -> RobotParams:
    return load_robot_params(CONFIGS / "robot" / "husky_beta.yaml")


@pytest.fixture(scope="module")
def model(params: RobotParams) -> RobotModel:
    return RobotModel.load(params.urdf_path(CONFIGS))


def state(tick: int, roll: float = 0.0, z: float = 0.45) -> RobotState:
    s = sample_state(tick)
    return msgspec.structs.replace(
        s, base_rpy_rad=(roll, 0.0, 0.0), base_pos_m=(0.0, 0.0, z), t_s=tick / HZ
    )


def test_defaults_are_the_evaluations_fall_criterion() -> None:
    """The detector fires only after a state thrustwalk.metrics already counts as a fall."""
    cfg = FallConfig()
    assert np.isclose(np.radians(cfg.max_tilt_deg), FALL_TILT_RAD)
    assert cfg.min_height_fraction == FALL_HEIGHT_FRACTION
    assert cfg.hold_s > 0.0


def test_tilt_or_height_held_for_the_hold_time_latches() -> None:
    det = FallDetector(FallConfig(hold_s=0.01), stand_height_m=0.47, control_hz=HZ)  # 5 ticks
    assert det.hold_ticks == 5
    for k in range(4):  # beyond the limit, but not long enough
        assert not det.update(state(k, roll=1.1))
    assert not det.update(state(4, roll=0.2))  # back inside: the hold restarts
    for k in range(5, 9):
        assert not det.update(state(k, roll=-1.1))
    assert det.update(state(9, roll=-1.1))
    assert det.fallen and det.tick == 9 and "roll -63.0°" in det.reason
    assert not det.update(state(10))  # latched: fires once, stays fallen
    assert det.fallen
    det.reset()
    assert not det.fallen and det.reason == ""
    for k in range(4):
        assert not det.update(state(k, z=0.2))  # below half the stand height
    assert det.update(state(4, z=0.2)) and "base height 0.200 m" in det.reason


def test_disabled_never_fires() -> None:
    det = FallDetector(FallConfig(enabled=False), stand_height_m=0.47, control_hz=HZ)
    assert not any(det.update(state(k, roll=3.0, z=0.0)) for k in range(100))


def _inbox(params: RobotParams, model: RobotModel, drops: DropCounter) -> CommandInbox:
    return plant_inbox(
        model,
        stand_rad=np.array(params.stand.joint_angles_rad),
        thruster=params.thruster,
        safety=SafetyConfig(fall=FallConfig(hold_s=0.0)),  # one state is enough
        control_hz=HZ,
        drops=drops,
        due=None,
        stand_height_m=params.stand.base_height_m,
    )


def _thrust(params: RobotParams, tick: int, f: float) -> ThrustCommand:
    speeds = speed_for_thrust(params.thruster, np.full(4, f))
    return ThrustCommand(tick=tick, thrust_n=(f,) * 4, prop_speed_rad_s=tuple(speeds.tolist()))


def test_fault_zeroes_thrust_holds_the_measured_pose_and_refuses_until_reset(
    params: RobotParams, model: RobotModel
) -> None:
    drops = DropCounter()
    inbox = _inbox(params, model, drops)
    stand = np.array(params.stand.joint_angles_rad)
    assert inbox.on_thrust(_thrust(params, 0, 10.0), 0) is Verdict.ACCEPTED
    assert inbox.on_joints(JointCommand(tick=0, joint_pos_rad=tuple(stand)), 0) is Verdict.ACCEPTED
    assert not inbox.observe(state(1))
    sel = inbox.select(1)
    assert sel.prop_speed_rad_s.max() > 0 and not sel.fault
    measured = stand + 0.05
    fallen = msgspec.structs.replace(state(2, roll=1.2), joint_pos_rad=tuple(measured))
    assert inbox.observe(fallen)
    assert inbox.fault_gauges() == {"fault": 1.0} and "fall at t=0.004 s" in inbox.fault_reason
    sel = inbox.select(2)  # the very next step: thrust 0 (at once, as the e-stop) and hold
    assert sel.fault and sel.estop
    np.testing.assert_array_equal(sel.prop_speed_rad_s, 0.0)
    np.testing.assert_array_equal(sel.joint_target_rad, measured)
    assert inbox.on_thrust(_thrust(params, 2, 10.0), 2) is Verdict.REFUSED
    cmd = JointCommand(tick=2, joint_pos_rad=tuple(stand))
    assert inbox.on_joints(cmd, 2) is Verdict.REFUSED
    assert drops.snapshot() == {"cmd/thrust:fault": 1, "cmd/joints:fault": 1}
    # the e-stop's release does not clear it, a good state does not either
    inbox.on_estop(EStop(engaged=True, reason="t"))
    inbox.on_estop(EStop(engaged=False))
    assert not inbox.observe(state(3))
    for tick in range(3, 600):
        sel = inbox.select(tick)
        assert sel.fault
        np.testing.assert_array_equal(sel.joint_target_rad, measured)
        np.testing.assert_array_equal(sel.prop_speed_rad_s, 0.0)
    inbox.reset()  # the plant's reset clears it
    assert inbox.fault_reason == "" and inbox.fault_gauges() == {"fault": 0.0}
    assert not inbox.select(0).fault
    assert inbox.on_thrust(_thrust(params, 0, 10.0), 0) is Verdict.ACCEPTED
    assert inbox.observe(state(1, roll=1.2))  # the detector was reset too


def test_held_pose_is_clipped_to_the_limits(params: RobotParams, model: RobotModel) -> None:
    inbox = _inbox(params, model, DropCounter())
    q = model.joint_upper_rad + 0.3
    inbox.observe(msgspec.structs.replace(state(1, roll=1.2), joint_pos_rad=tuple(q)))
    np.testing.assert_array_equal(inbox.select(1).joint_target_rad, model.joint_upper_rad)


def test_no_stand_height_no_detection(params: RobotParams, model: RobotModel) -> None:
    inbox = plant_inbox(
        model,
        stand_rad=np.array(params.stand.joint_angles_rad),
        thruster=params.thruster,
        safety=SafetyConfig(),
        control_hz=HZ,
        drops=DropCounter(),
        due=None,
    )
    assert inbox.fall is None
    assert not any(inbox.observe(state(k, roll=2.0)) for k in range(50))


def test_lockstep_plants_detect_only_with_in_lockstep(
    params: RobotParams, model: RobotModel
) -> None:
    from shared.ticks import Due  # noqa: PLC0415

    due = [Due(service="gait", topic="cmd/joints", every_ticks=1)]
    for in_lockstep, expect in ((False, False), (True, True)):
        inbox = plant_inbox(
            model,
            stand_rad=np.array(params.stand.joint_angles_rad),
            thruster=params.thruster,
            safety=SafetyConfig(fall=FallConfig(hold_s=0.0, in_lockstep=in_lockstep)),
            control_hz=HZ,
            drops=DropCounter(),
            due=due,
            stand_height_m=params.stand.base_height_m,
        )
        assert (inbox.fall is not None) is expect
        assert inbox.observe(state(1, roll=1.2)) is expect
