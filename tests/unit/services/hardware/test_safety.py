"""The hardware supervisor: arming, e-stop, faults, joint limits and rate limits (pure)."""

from __future__ import annotations

import numpy as np
import pytest

from services.hardware.safety import Supervisor
from shared.config.hardware import HardwareSafetyConfig
from shared.inbox import Selection

LOWER, UPPER = np.full(12, -1.0), np.full(12, 1.0)
DT = 0.002
SPEED = np.full(4, 300.0)


def make(initial: float = 0.0) -> Supervisor:
    return Supervisor(
        HardwareSafetyConfig(max_joint_speed_rad_s=2.0, soft_limit_margin_rad=0.05),
        joint_lower_rad=LOWER,
        joint_upper_rad=UPPER,
        control_dt_s=DT,
        initial_goal_rad=np.full(12, initial),
        v_max_rad_s=733.0,
    )


def sel(
    target: float = 0.0, thrust_age: int = 0, estop: bool = False, speed: np.ndarray = SPEED
) -> Selection:
    return Selection(
        joint_target_rad=np.full(12, target),
        prop_speed_rad_s=speed,
        joint_age_ticks=0,
        thrust_age_ticks=thrust_age,
        estop=estop,
        joint_timed_out=False,
        thrust_timed_out=False,
    )


def arm(sup: Supervisor, tick: int) -> None:
    assert sup.why_not_arm([], estop=False) == ""
    assert sup.finish_arm(sup.begin_arm(), tick)


def test_thrust_is_zero_until_explicitly_armed() -> None:
    sup = make()
    for tick in range(5):
        d = sup.step(sel(), tick, [])
        assert not d.thrust_live and not d.prop_speed_rad_s.any()
    arm(sup, tick=5)
    assert sup.step(sel(thrust_age=0), 5, []).prop_speed_rad_s.tolist() == [300.0] * 4


def test_a_command_from_before_the_arm_does_not_spin_the_props() -> None:
    sup = make()
    arm(sup, tick=10)
    assert not sup.step(sel(thrust_age=3), 11, []).thrust_live  # answers tick 8 < 10
    assert sup.step(sel(thrust_age=1), 11, []).thrust_live  # answers tick 10
    assert not sup.step(sel(thrust_age=-1), 12, []).thrust_live  # timed out: zero


def test_arming_is_refused_with_a_fault_or_the_estop() -> None:
    sup = make()
    assert "e-stop" in sup.why_not_arm([], estop=True)
    assert "link lost" in sup.why_not_arm(["flight controller link lost"], estop=False)


def test_estop_disarms_in_the_same_tick_and_the_goals_follow_the_inbox_rate_limited() -> None:
    sup = make()
    arm(sup, tick=0)
    for tick in range(10):
        moving = sup.step(sel(target=0.5), tick, [])
    d = sup.step(sel(target=0.9, estop=True), 10, [])
    assert not sup.armed and sup.reason == "e-stop"
    assert not d.prop_speed_rad_s.any()
    # the inbox's controlled stop goes through: toward 0.9, one rate-limited step
    assert d.joint_goal_rad == pytest.approx(moving.joint_goal_rad + sup.max_step_rad)
    after = sup.step(sel(target=0.9, estop=False), 11, [])
    assert not after.thrust_live  # disarm is latched: the release does not re-arm


def test_a_fault_disarms_and_stays_disarmed() -> None:
    sup = make()
    arm(sup, tick=0)
    assert sup.step(sel(), 1, []).thrust_live
    d = sup.step(sel(), 2, ["servo link lost: FL_knee"])
    assert not d.thrust_live and not sup.armed and "FL_knee" in sup.reason
    assert not sup.step(sel(), 3, []).thrust_live


def test_a_disarm_while_the_fc_arms_voids_the_arm() -> None:
    sup = make()
    token = sup.begin_arm()
    sup.disarm("e-stop")
    assert not sup.finish_arm(token, 5)
    assert not sup.armed


def test_joint_goals_are_rate_limited_and_kept_inside_the_soft_limits() -> None:
    sup = make(initial=-0.9)  # start pose: ramp from there, not a jump
    d = sup.step(sel(target=5.0), 0, [])
    assert d.joint_goal_rad == pytest.approx(np.full(12, -0.9 + 2.0 * DT))
    for tick in range(2000):
        d = sup.step(sel(target=5.0), tick, [])
    assert d.joint_goal_rad == pytest.approx(np.full(12, 0.95))  # 1.0 - margin


def test_rotor_speed_is_capped() -> None:
    sup = make()
    arm(sup, tick=0)
    d = sup.step(sel(speed=np.array([0.0, 100.0, 800.0, -5.0])), 0, [])
    assert d.prop_speed_rad_s.tolist() == [0.0, 100.0, 733.0, 0.0]


def test_shutdown_hold_freezes_the_pose_and_refuses_arming() -> None:
    sup = make()
    sup.holding = True
    assert sup.step(sel(target=0.5), 0, []).joint_goal_rad == pytest.approx(np.zeros(12))
    assert sup.why_not_arm([], estop=False) == "shutting down"
