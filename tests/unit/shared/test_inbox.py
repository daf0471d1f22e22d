"""The plant's command inbox: limits, tick sequencing, safety fallbacks, drop counters.

The e-stop's controlled stop has its own tests (test_inbox_estop.py).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from shared.bus import DropCounter
from shared.config.robot import RobotParams, load_robot_params
from shared.config.sim import SafetyConfig
from shared.inbox import CommandInbox, Verdict, speed_for_thrust
from shared.messages import JointCommand, ThrustCommand
from shared.robot import RobotModel

CONFIGS = Path(__file__).resolve().parents[3] / "configs"


@pytest.fixture(scope="module")
def params() -> RobotParams:
    return load_robot_params(CONFIGS / "robot" / "husky_beta.yaml")


@pytest.fixture(scope="module")
def model(params: RobotParams) -> RobotModel:
    return RobotModel.load(params.urdf_path(CONFIGS))


def _inbox(
    params: RobotParams, model: RobotModel, *, lockstep: bool, every: int = 1
) -> CommandInbox:
    return CommandInbox(
        joint_lower_rad=model.joint_lower_rad,
        joint_upper_rad=model.joint_upper_rad,
        stand_rad=np.array(params.stand.joint_angles_rad),
        thruster=params.thruster,
        safety=SafetyConfig(joint_cmd_timeout_s=0.02, thrust_cmd_timeout_s=0.04),  # 10, 20 ticks
        control_hz=500,
        drops=DropCounter(),
        lockstep=lockstep,
        every_ticks={"cmd/thrust": every},
    )


def _thrust(params: RobotParams, tick: int, f: float) -> ThrustCommand:
    speeds = speed_for_thrust(params.thruster, np.full(4, f))
    return ThrustCommand(tick=tick, thrust_n=(f,) * 4, prop_speed_rad_s=tuple(speeds.tolist()))


def test_no_commands_hold_the_stand_pose_with_zero_thrust(
    params: RobotParams, model: RobotModel
) -> None:
    sel = _inbox(params, model, lockstep=True).select(0)
    np.testing.assert_array_equal(sel.joint_target_rad, params.stand.joint_angles_rad)
    np.testing.assert_array_equal(sel.prop_speed_rad_s, 0.0)
    assert (sel.joint_age_ticks, sel.thrust_age_ticks, sel.estop) == (-1, -1, False)


def test_valid_commands_are_applied_with_their_ages(params: RobotParams, model: RobotModel) -> None:
    inbox = _inbox(params, model, lockstep=False)
    q = tuple(np.array(params.stand.joint_angles_rad) + 0.05)
    assert inbox.on_joints(JointCommand(tick=3, joint_pos_rad=q), 5) is Verdict.ACCEPTED
    assert inbox.on_thrust(_thrust(params, 4, 10.0), 5) is Verdict.ACCEPTED
    sel = inbox.select(5)
    np.testing.assert_allclose(sel.joint_target_rad, q)
    np.testing.assert_allclose(params.thruster.c_f_n_s2_per_rad2 * sel.prop_speed_rad_s**2, 10.0)
    assert (sel.joint_age_ticks, sel.thrust_age_ticks) == (2, 1)


def test_out_of_range_and_inconsistent_commands_are_refused_and_counted(
    params: RobotParams, model: RobotModel
) -> None:
    inbox = _inbox(params, model, lockstep=True)
    drops: DropCounter = inbox._drops
    q = list(params.stand.joint_angles_rad)
    q[2] = float(model.joint_upper_rad[2]) + 0.1
    assert inbox.on_joints(JointCommand(tick=0, joint_pos_rad=tuple(q)), 0) is Verdict.REFUSED
    too_much = _thrust(params, 0, params.thruster.f_max_n)
    too_much = ThrustCommand(
        tick=0, thrust_n=(40.0,) * 4, prop_speed_rad_s=too_much.prop_speed_rad_s
    )
    assert inbox.on_thrust(too_much, 0) is Verdict.REFUSED
    mismatch = ThrustCommand(tick=0, thrust_n=(10.0,) * 4, prop_speed_rad_s=(100.0,) * 4)
    assert inbox.on_thrust(mismatch, 0) is Verdict.REFUSED
    assert drops.snapshot() == {
        "cmd/joints:out_of_range": 1,
        "cmd/thrust:out_of_range": 1,
        "cmd/thrust:inconsistent": 1,
    }
    sel = inbox.select(0)  # nothing taken: still the fallbacks
    np.testing.assert_array_equal(sel.joint_target_rad, params.stand.joint_angles_rad)
    assert sel.thrust_age_ticks == -1


def test_stale_and_future_ticks_are_ignored_and_counted(
    params: RobotParams, model: RobotModel
) -> None:
    stand = tuple(params.stand.joint_angles_rad)
    lock = _inbox(params, model, lockstep=True)
    assert lock.on_joints(JointCommand(tick=4, joint_pos_rad=stand), 5) is Verdict.IGNORED
    assert lock.on_joints(JointCommand(tick=6, joint_pos_rad=stand), 5) is Verdict.IGNORED
    assert lock.on_joints(JointCommand(tick=5, joint_pos_rad=stand), 5) is Verdict.ACCEPTED
    assert lock._drops.snapshot() == {"cmd/joints:stale": 1, "cmd/joints:future_tick": 1}
    real = _inbox(params, model, lockstep=False)  # realtime: older ticks are fine, not older
    assert real.on_joints(JointCommand(tick=4, joint_pos_rad=stand), 9) is Verdict.ACCEPTED
    assert real.on_joints(JointCommand(tick=3, joint_pos_rad=stand), 9) is Verdict.IGNORED
    assert real._drops.snapshot() == {"cmd/joints:stale": 1}


def test_timeouts_hold_the_pose_and_zero_the_thrust(params: RobotParams, model: RobotModel) -> None:
    inbox = _inbox(params, model, lockstep=False)
    q = tuple(np.array(params.stand.joint_angles_rad) - 0.05)
    inbox.on_joints(JointCommand(tick=0, joint_pos_rad=q), 0)
    inbox.on_thrust(_thrust(params, 0, 5.0), 0)
    sel = inbox.select(20)  # joint timeout 10 ticks: held (not dropped); thrust 20: still on
    np.testing.assert_allclose(sel.joint_target_rad, q)
    assert sel.joint_timed_out and not sel.thrust_timed_out
    assert sel.prop_speed_rad_s[0] > 0 and sel.thrust_age_ticks == 20
    sel = inbox.select(21)
    assert sel.thrust_timed_out and sel.thrust_age_ticks == -1
    np.testing.assert_array_equal(sel.prop_speed_rad_s, 0.0)


def test_lockstep_ignores_scheduled_commands_for_ticks_not_due(
    params: RobotParams, model: RobotModel
) -> None:
    inbox = _inbox(params, model, lockstep=True, every=5)
    assert inbox.on_thrust(_thrust(params, 3, 1.0), 3) is Verdict.IGNORED
    assert inbox.on_thrust(_thrust(params, 5, 1.0), 5) is Verdict.ACCEPTED
    assert inbox._drops.snapshot() == {"cmd/thrust:not_due": 1}
