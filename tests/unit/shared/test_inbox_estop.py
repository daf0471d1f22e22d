"""The inbox's e-stop: a controlled stop to the e-stop pose, and a release through the stand pose.

The inbox is driven as the lockstep plant drives it: per tick k, the controllers' commands for
k, then ``select(k)``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import numpy.typing as npt
import pytest

from shared.bus import DropCounter
from shared.config.robot import RobotParams, load_robot_params
from shared.config.sim import SafetyConfig
from shared.estop import EStopPhase, estop_pose, ramp_ticks, smoothstep
from shared.inbox import CommandInbox, Selection, Verdict, speed_for_thrust
from shared.messages import EStop, JointCommand, ThrustCommand
from shared.robot import RobotModel

FloatArray = npt.NDArray[np.float64]
CONFIGS = Path(__file__).resolve().parents[3] / "configs"
HZ = 500
SAFETY = SafetyConfig(estop_ramp_s=0.3, estop_resume_s=0.1, estop_max_joint_speed_rad_s=2.0)
RAMP, RESUME = 150, 50  # the two ramps in ticks at 500 Hz


@pytest.fixture(scope="module")
def params() -> RobotParams:
    return load_robot_params(CONFIGS / "robot" / "husky_beta.yaml")


@pytest.fixture(scope="module")
def model(params: RobotParams) -> RobotModel:
    return RobotModel.load(params.urdf_path(CONFIGS))


@pytest.fixture(scope="module")
def stand(params: RobotParams) -> FloatArray:
    return np.array(params.stand.joint_angles_rad)


@pytest.fixture(scope="module")
def pose(model: RobotModel, stand: FloatArray) -> FloatArray:
    return estop_pose(model, stand, SAFETY)


def _inbox(
    params: RobotParams,
    model: RobotModel,
    pose: FloatArray,
    safety: SafetyConfig = SAFETY,
    *,
    every: int = 5,
    initial: FloatArray | None = None,
) -> CommandInbox:
    return CommandInbox(
        joint_lower_rad=model.joint_lower_rad,
        joint_upper_rad=model.joint_upper_rad,
        stand_rad=np.array(params.stand.joint_angles_rad),
        thruster=params.thruster,
        safety=safety,
        control_hz=HZ,
        drops=DropCounter(),
        lockstep=True,
        every_ticks={"cmd/thrust": every},
        initial_rad=initial,
        estop_rad=pose,
    )


def _phase(inbox: CommandInbox) -> EStopPhase:
    return inbox.estop_phase  # through a call: mypy would narrow the attribute across steps


def _thrust(params: RobotParams, tick: int, f: float) -> ThrustCommand:
    speeds = speed_for_thrust(params.thruster, np.full(4, f))
    return ThrustCommand(tick=tick, thrust_n=(f,) * 4, prop_speed_rad_s=tuple(speeds.tolist()))


def _tick(
    inbox: CommandInbox, params: RobotParams, tick: int, q: FloatArray
) -> tuple[Selection, Verdict, Verdict | None]:
    """One lockstep tick: a joint command ``q`` and (every 5 ticks) 8 N of thrust, then select."""
    vj = inbox.on_joints(JointCommand(tick=tick, joint_pos_rad=tuple(q.tolist())), tick)
    vt = inbox.on_thrust(_thrust(params, tick, 8.0), tick) if tick % 5 == 0 else None
    return inbox.select(tick), vj, vt


def _mid_stride(stand: FloatArray) -> FloatArray:
    q = stand.copy()
    q[[1, 10]] += 0.25  # FL, RR hips forward, knees bent: a swing pair
    q[[2, 11]] -= 0.35
    q[[4, 7]] -= 0.15
    return q


def _engaged(
    params: RobotParams, model: RobotModel, stand: FloatArray, pose: FloatArray
) -> tuple[CommandInbox, FloatArray, int]:
    """An inbox that applied mid-stride commands with thrust for 10 ticks, then the e-stop."""
    inbox = _inbox(params, model, pose)
    q = _mid_stride(stand)
    for tick in range(10):
        sel, _, _ = _tick(inbox, params, tick, q)
    assert sel.prop_speed_rad_s.any() and not sel.estop
    inbox.on_estop(EStop(engaged=True, reason="test"))
    return inbox, q, 10


def test_the_ramp_starts_at_the_engagement_targets_and_ends_at_the_estop_pose(
    params: RobotParams, model: RobotModel, stand: FloatArray, pose: FloatArray
) -> None:
    inbox, q0, start = _engaged(params, model, stand, pose)
    targets = [q0]
    for tick in range(start, start + RAMP + 100):
        sel, _, _ = _tick(inbox, params, tick, stand + 0.1)
        targets.append(sel.joint_target_rad)
        assert sel.estop
    steps = np.abs(np.diff(np.array(targets), axis=0)).max(axis=1)
    distance = float(np.abs(pose - q0).max())
    np.testing.assert_allclose(targets[1], q0 + smoothstep(1 / RAMP) * (pose - q0))
    assert steps[0] < 1e-3 * distance  # no step at engagement: it starts where it was
    assert steps.max() <= 1.5 * distance / RAMP + 1e-12  # the smoothstep's peak speed
    assert steps.max() <= SAFETY.estop_max_joint_speed_rad_s / HZ
    np.testing.assert_array_equal(targets[RAMP], pose)  # there after estop_ramp_s
    assert not np.array_equal(targets[RAMP - 1], pose)
    for t in targets[RAMP:]:
        np.testing.assert_array_equal(t, pose)  # and held
    assert _phase(inbox) is EStopPhase.HOLDING


def test_thrust_is_zero_at_once_and_the_controllers_are_refused_with_a_reason(
    params: RobotParams, model: RobotModel, stand: FloatArray, pose: FloatArray
) -> None:
    inbox, _, start = _engaged(params, model, stand, pose)
    for tick in range(start, start + 400):
        sel, vj, vt = _tick(inbox, params, tick, stand + 0.1)
        assert sel.estop and sel.thrust_age_ticks == -1
        np.testing.assert_array_equal(sel.prop_speed_rad_s, 0.0)
        assert vj is Verdict.REFUSED and vt in (None, Verdict.REFUSED)
    assert inbox._drops.snapshot() == {"cmd/joints:estop": 400, "cmd/thrust:estop": 80}
    assert inbox.estop_detail() == "e-stop engaged (test): holding the e-stop pose"


def test_a_long_way_stretches_the_ramp_to_the_speed_limit(
    params: RobotParams, model: RobotModel, stand: FloatArray
) -> None:
    far = stand.copy()
    far[2::3] -= 1.0  # every knee 1 rad away: 1.5 rad / 0.3 s = 5 rad/s peak, above 2 rad/s
    inbox = _inbox(params, model, far)
    _tick(inbox, params, 0, stand)
    inbox.on_estop(EStop(engaged=True))
    n = ramp_ticks(stand, far, RAMP, SAFETY.estop_max_joint_speed_rad_s / HZ)
    assert n == 375  # 1.5 rad at 2 rad/s: 0.75 s
    prev = stand
    for tick in range(1, n + 1):
        sel, _, _ = _tick(inbox, params, tick, stand)
        assert np.abs(sel.joint_target_rad - prev).max() <= 2.0 / HZ + 1e-12
        prev = sel.joint_target_rad
    np.testing.assert_array_equal(prev, far)


def _run(inbox: CommandInbox, params: RobotParams, ticks: range, q: FloatArray) -> Selection:
    for tick in ticks:
        sel, _, _ = _tick(inbox, params, tick, q)
    return sel


def test_release_returns_through_the_stand_pose_and_waits_for_new_commands(
    params: RobotParams, model: RobotModel, stand: FloatArray, pose: FloatArray
) -> None:
    inbox, _, start = _engaged(params, model, stand, pose)
    _run(inbox, params, range(start, start + 200), stand + 0.1)
    inbox.on_estop(EStop(engaged=False))
    assert _phase(inbox) is EStopPhase.RETURNING
    assert inbox.estop_detail() == "e-stop released: returning to the stand pose"
    prev, back = pose, start + 200
    for tick in range(back, back + RAMP):  # the e-stop pose -> the stand pose
        sel, vj, _ = _tick(inbox, params, tick, stand + 0.1)
        assert vj is Verdict.REFUSED and np.abs(sel.joint_target_rad - prev).max() < 0.01
        assert sel.estop == (tick < back + RAMP - 1)
        prev = sel.joint_target_rad
    np.testing.assert_array_equal(sel.joint_target_rad, stand)
    # the state that last step makes is the first to report the release: earlier answers
    # are refused, and the stand pose is held while no command comes (realtime), thrust 0
    last = back + RAMP - 1
    stale = JointCommand(tick=last, joint_pos_rad=tuple((stand + 0.1).tolist()))
    assert inbox.on_joints(stale, last) is Verdict.REFUSED
    assert _phase(inbox) is EStopPhase.WAITING and inbox.estop_detail() == ""
    for idle in range(last + 1, last + 30):
        sel = inbox.select(idle)
        np.testing.assert_array_equal(sel.joint_target_rad, stand)
        assert not sel.estop and not sel.prop_speed_rad_s.any()
    # new commands: from the stand pose to them over estop_resume_s, thrust taken at once
    new, first = stand + 0.05, last + 30
    for tick in range(first, first + RESUME):
        sel, vj, vt = _tick(inbox, params, tick, new)
        assert vj is Verdict.ACCEPTED and vt in (None, Verdict.ACCEPTED)
        x = (tick - first + 1) / RESUME
        np.testing.assert_allclose(sel.joint_target_rad, stand + smoothstep(x) * 0.05)
        assert sel.prop_speed_rad_s.any() == (tick >= first + (-first) % 5)  # due every 5
    np.testing.assert_array_equal(sel.joint_target_rad, new)
    assert _phase(inbox) is EStopPhase.OFF and inbox.estop_detail() == ""
    sel, _, _ = _tick(inbox, params, first + RESUME, new + 0.01)  # then the commands as they are
    np.testing.assert_array_equal(sel.joint_target_rad, new + 0.01)


def test_a_release_mid_ramp_to_the_stand_pose_goes_on_home(
    params: RobotParams, model: RobotModel, stand: FloatArray
) -> None:
    inbox, _, start = _engaged(params, model, stand, stand)  # the e-stop pose IS the stand
    _run(inbox, params, range(start, start + 50), stand)
    inbox.on_estop(EStop(engaged=False))  # the same ramp goes on
    assert _phase(inbox) is EStopPhase.RETURNING
    end = start + RAMP - 1  # the ramp's last tick
    for tick in range(start + 50, end + 1):
        sel, _, _ = _tick(inbox, params, tick, stand + 0.1)
        assert sel.estop == (tick < end)
    np.testing.assert_array_equal(sel.joint_target_rad, stand)
    assert _phase(inbox) is EStopPhase.WAITING
    inbox.on_estop(EStop(engaged=True))  # at the e-stop pose already: nothing to ramp
    assert _phase(inbox) is EStopPhase.HOLDING
    _run(inbox, params, range(end + 1, end + 20), stand + 0.1)
    inbox.on_estop(EStop(engaged=False))  # at the stand already: waits at once
    assert _phase(inbox) is EStopPhase.WAITING
    # the first command answers the state after the next step; the one for this tick does not
    assert inbox.on_joints(JointCommand(tick=end + 20, joint_pos_rad=tuple(stand)), end + 20) is (
        Verdict.REFUSED
    )
    assert not inbox.select(end + 20).estop
    sel, vj, _ = _tick(inbox, params, end + 21, stand + 0.1)
    assert vj is Verdict.ACCEPTED and _phase(inbox) is EStopPhase.RESUMING


def test_no_joint_command_since_the_reset_holds_the_initial_pose(
    params: RobotParams, model: RobotModel, stand: FloatArray, pose: FloatArray
) -> None:
    woke = stand + 0.2  # hardware: the pose the legs woke up in
    inbox = _inbox(params, model, pose, initial=woke)
    inbox.on_estop(EStop(engaged=True))
    for tick in range(300):
        sel = inbox.select(tick)
        np.testing.assert_array_equal(sel.joint_target_rad, woke)
        assert sel.estop
    inbox.on_estop(EStop(engaged=False))
    sel = inbox.select(300)
    np.testing.assert_array_equal(sel.joint_target_rad, woke)
    assert not sel.estop and _phase(inbox) is EStopPhase.WAITING


def test_the_estop_survives_a_reset_holding_the_initial_pose(
    params: RobotParams, model: RobotModel, stand: FloatArray, pose: FloatArray
) -> None:
    inbox, _, start = _engaged(params, model, stand, pose)
    _run(inbox, params, range(start, start + 20), stand)
    inbox.reset()
    assert inbox.estop and _phase(inbox) is EStopPhase.HOLDING
    sel, vj, _ = _tick(inbox, params, 0, stand + 0.1)
    assert sel.estop and vj is Verdict.REFUSED
    np.testing.assert_array_equal(sel.joint_target_rad, stand)


def test_gauges_name_the_phase(
    params: RobotParams, model: RobotModel, stand: FloatArray, pose: FloatArray
) -> None:
    inbox = _inbox(params, model, pose)
    off = {"estop_engaged": 0.0, "estop_phase": 0.0, "controller_lost": 0.0}
    off |= {"controller_lost_stops": 0.0, "router_lost": 0.0, "router_lost_stops": 0.0}
    assert inbox.estop_gauges() == off
    inbox, _, _ = _engaged(params, model, stand, pose)
    assert inbox.estop_gauges() == {**off, "estop_engaged": 1.0, "estop_phase": 1.0}
    assert inbox.estop_detail() == "e-stop engaged (test): ramping to the e-stop pose"


def test_the_centred_pose_puts_the_feet_around_the_com_at_the_stand_height(
    model: RobotModel, stand: FloatArray, pose: FloatArray
) -> None:
    feet, stand_feet = model.foot_positions_body(pose), model.foot_positions_body(stand)
    com_x = float(model.com_body(stand)[0])
    assert feet[:, 0].mean() == pytest.approx(com_x, abs=1e-9)
    np.testing.assert_allclose(feet[:, 1:], stand_feet[:, 1:], atol=1e-9)
    np.testing.assert_allclose(np.diff(feet[:, 0] - stand_feet[:, 0]), 0.0, atol=1e-9)
    np.testing.assert_array_equal(estop_pose(model, stand, SafetyConfig(estop_pose="stand")), stand)
    crouch = estop_pose(model, stand, SafetyConfig(estop_crouch_m=0.05))
    np.testing.assert_allclose(
        model.foot_positions_body(crouch)[:, 2], stand_feet[:, 2] + 0.05, atol=1e-9
    )
    with pytest.raises(ValueError, match="out of the legs' reach"):
        estop_pose(model, stand, SafetyConfig(estop_crouch_m=0.4))


LOST = 100  # controller_lost_s 0.2 s at 500 Hz


def test_silent_controllers_get_the_controlled_stop_and_their_next_command_releases_it(
    params: RobotParams, model: RobotModel, stand: FloatArray, pose: FloatArray
) -> None:
    inbox = _inbox(params, model, pose)
    q = _mid_stride(stand)
    for tick in range(10):
        sel, _, _ = _tick(inbox, params, tick, q)
    silent = range(10, 10 + LOST)  # the last commands are for tick 9: held until they are lost
    for tick in silent:
        sel = inbox.select(tick)
        np.testing.assert_array_equal(sel.joint_target_rad, q)
        assert not sel.estop and inbox.estop_gauges()["controller_lost"] == 0.0
    lost = silent.stop
    sel = inbox.select(lost)
    assert sel.estop and not sel.prop_speed_rad_s.any()
    assert _phase(inbox) is EStopPhase.RAMPING and inbox.estop_gauges()["controller_lost"] == 1.0
    assert inbox.estop_detail() == (
        "e-stop engaged (controller lost: no joint command for 0.2 s): ramping to the e-stop pose"
    )
    for tick in range(lost + 1, lost + RAMP + 10):
        sel = inbox.select(tick)
    np.testing.assert_array_equal(sel.joint_target_rad, pose)
    assert _phase(inbox) is EStopPhase.HOLDING
    back = lost + RAMP + 10
    _, vj, _ = _tick(inbox, params, back, stand + 0.05)  # the controllers are back
    assert vj is Verdict.REFUSED  # it answered a stopped state; it released the stop
    assert not inbox.estop and _phase(inbox) is EStopPhase.RETURNING
    assert inbox.estop_gauges()["controller_lost"] == 0.0
    assert inbox.estop_gauges()["controller_lost_stops"] == 1.0
    for tick in range(back + 1, back + 2 * RAMP):
        sel, vj, _ = _tick(inbox, params, tick, stand + 0.05)
    assert _phase(inbox) is EStopPhase.OFF and vj is Verdict.ACCEPTED
    np.testing.assert_array_equal(sel.joint_target_rad, stand + 0.05)


def test_an_operator_estop_takes_over_a_controller_lost_stop(
    params: RobotParams, model: RobotModel, stand: FloatArray, pose: FloatArray
) -> None:
    inbox = _inbox(params, model, pose)
    for tick in range(10):
        _tick(inbox, params, tick, stand)
    for tick in range(10, 12 + LOST):
        inbox.select(tick)
    assert inbox.controller_lost
    inbox.on_estop(EStop(engaged=True, reason="operator"))
    assert inbox.estop and not inbox.controller_lost
    for tick in range(12 + LOST, 20 + LOST):
        sel, vj, _ = _tick(inbox, params, tick, stand + 0.05)
        assert vj is Verdict.REFUSED and sel.estop  # only the operator's release ends it
    assert inbox.estop_detail().startswith("e-stop engaged (operator)")


def test_a_plant_never_commanded_is_not_stopped_for_silence(
    params: RobotParams, model: RobotModel, pose: FloatArray
) -> None:
    inbox = _inbox(params, model, pose)
    for tick in range(3 * LOST):
        sel = inbox.select(tick)
        assert not sel.estop
    assert not inbox.controller_lost and _phase(inbox) is EStopPhase.OFF


def test_a_lost_router_stops_the_robot_though_the_controllers_command_and_its_return_releases(
    params: RobotParams, model: RobotModel, stand: FloatArray, pose: FloatArray
) -> None:
    inbox = _inbox(params, model, pose)
    q = _mid_stride(stand)
    for tick in range(10):
        _tick(inbox, params, tick, q)
    inbox.on_router(False)
    assert inbox.estop and inbox.router_lost and not inbox.controller_lost
    assert inbox.estop_detail().startswith("e-stop engaged (router lost: no operator can reach")
    for tick in range(10, 10 + RAMP + 10):  # the peers' commands still come: refused
        sel, vj, vt = _tick(inbox, params, tick, q)
        assert vj is Verdict.REFUSED and vt in {Verdict.REFUSED, None} and sel.estop
        assert not sel.prop_speed_rad_s.any()
    np.testing.assert_array_equal(sel.joint_target_rad, pose)
    inbox.on_router(False)  # a repeat changes nothing
    assert inbox.estop_gauges()["router_lost_stops"] == 1.0
    inbox.on_router(True)
    assert not inbox.estop and not inbox.router_lost and _phase(inbox) is EStopPhase.RETURNING
    back = 20 + RAMP
    for tick in range(back, back + 2 * RAMP + RESUME):
        sel, vj, _ = _tick(inbox, params, tick, stand + 0.05)
    assert _phase(inbox) is EStopPhase.OFF and vj is Verdict.ACCEPTED
    np.testing.assert_array_equal(sel.joint_target_rad, stand + 0.05)


def test_the_router_coming_back_does_not_release_an_operators_estop(
    params: RobotParams, model: RobotModel, stand: FloatArray, pose: FloatArray
) -> None:
    inbox = _inbox(params, model, pose)
    _tick(inbox, params, 0, stand)
    inbox.on_router(False)
    inbox.on_estop(EStop(engaged=True, reason="operator"))
    assert not inbox.router_lost
    inbox.on_router(True)
    assert inbox.estop and inbox.estop_detail().startswith("e-stop engaged (operator)")
    inbox.on_estop(EStop(engaged=True, reason="operator"))
    inbox.on_router(False)  # engaged already: the operator's stop stays the operator's
    assert not inbox.router_lost and inbox.estop_gauges()["router_lost_stops"] == 1.0
