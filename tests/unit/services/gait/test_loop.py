"""The gait's message-level logic (services/gait/loop.py): ticks, resets, e-stop, requests."""

from __future__ import annotations

from pathlib import Path

import msgspec
import numpy as np
import pytest

from services.gait.command import Command
from services.gait.controller import GaitController
from services.gait.loop import GaitLoop, command_of
from shared.config import load_stack
from shared.config.robot import load_robot_params
from shared.messages import GaitCommand, GaitPhase, JointCommand, RobotState
from shared.robot import RobotModel
from thrustwalk.benchmarks.sample import sample_state

CFG = load_stack()
PARAMS = load_robot_params(CFG.path(CFG.robot_model))


@pytest.fixture(scope="module")
def robot() -> RobotModel:
    return RobotModel.load(PARAMS.urdf_path(Path(CFG.configs_dir)))


def make(robot: RobotModel, gait: str = "trot", vx: float = 0.3) -> GaitLoop:
    return GaitLoop(GaitController(robot, PARAMS, CFG.gait), Command(gait, vx))


def state(tick: int, *, estop: bool = False) -> RobotState:
    return msgspec.structs.replace(sample_state(tick), estop=estop)


def test_replies_carry_the_tick_and_valid_messages(robot: RobotModel) -> None:
    loop = make(robot)
    for tick in range(3):
        reply = loop.on_state(state(tick))
        assert reply.joints.tick == tick and reply.phase.tick == tick
    for msg, cls in ((reply.joints, JointCommand), (reply.phase, GaitPhase)):
        assert msgspec.json.decode(msgspec.json.encode(msg), type=cls) == msg


def test_replies_equal_messages_built_and_checked_by_their_constructors(robot: RobotModel) -> None:
    loop = make(robot)
    for tick in range(400):
        reply = loop.on_state(state(tick))
        for msg in (reply.joints, reply.phase):
            fields = msgspec.structs.asdict(msg)
            assert type(msg)(**fields) == msg  # the constructor's __post_init__ accepts them
            assert msgspec.json.encode(type(msg)(**fields)) == msgspec.json.encode(msg)


def test_a_non_finite_answer_is_refused_like_a_message_constructor_would(
    robot: RobotModel,
) -> None:
    loop = make(robot)
    loop.on_state(state(0))
    bad = state(1)
    msgspec.structs.force_setattr(bad, "base_rpy_rad", (float("nan"), 0.0, 0.0))
    with pytest.raises(ValueError, match="finite"):
        loop.on_state(bad)


def test_a_repeated_tick_is_answered_again_without_stepping(robot: RobotModel) -> None:
    loop = make(robot)
    first = loop.on_state(state(5))
    assert loop.on_state(state(5)) is first
    assert loop.controller.last_output.q_rad.tolist() == list(first.joints.joint_pos_rad)


def test_a_lower_tick_is_a_reset_that_restarts_the_schedule(robot: RobotModel) -> None:
    loop = make(robot)
    for tick in range(600):  # 1.2 s: walking
        reply = loop.on_state(state(tick))
    assert reply.phase.gait == "trot"
    reply = loop.on_state(state(0))
    assert loop.resets == 1
    assert reply.joints.tick == 0
    assert reply.phase.gait == "stand" and all(reply.phase.stance)
    for tick in range(1, 600):  # the scenario's command resumes after the start delay
        reply = loop.on_state(state(tick))
    assert reply.phase.gait == "trot"


@pytest.mark.parametrize("source", ["message", "state"])
def test_estop_holds_the_last_command_and_release_resumes(robot: RobotModel, source: str) -> None:
    loop = make(robot)
    for tick in range(400):
        before = loop.on_state(state(tick))
    if source == "message":
        loop.set_estop(True)
    held = [loop.on_state(state(t, estop=source == "state")) for t in range(400, 450)]
    assert all(r.joints.joint_pos_rad == held[0].joints.joint_pos_rad for r in held)
    assert held[0].phase.foot_target_body_m == before.phase.foot_target_body_m
    assert all(r.joints.tick == t for r, t in zip(held, range(400, 450), strict=True))
    loop.set_estop(False)
    after = loop.on_state(state(450))
    assert after.phase.gait == "stand"
    if source == "message":  # the plant did not report the e-stop: standing on the held pose
        start = held[-1].joints.joint_pos_rad
    else:  # the plant took the legs to its e-stop pose and back to the stand: from the stand
        fresh = make(robot)
        start = fresh.on_state(msgspec.structs.replace(state(450), tick=0)).joints.joint_pos_rad
    step = max(abs(a - b) for a, b in zip(after.joints.joint_pos_rad, start, strict=True))
    assert step < 1e-9 if source == "state" else step < 0.01
    for tick in range(451, 451 + 400):  # walking again after start_delay_s
        reply = loop.on_state(state(tick))
    assert reply.phase.gait == "trot"


def test_a_release_restarts_the_cycle_from_the_stand_only_after_the_plant_reported_it(
    robot: RobotModel,
) -> None:
    loop = make(robot)
    for tick in range(400):
        loop.on_state(state(tick))
    loop.set_estop(True)
    loop.on_state(state(400))  # the plant had not stopped yet ...
    loop.on_state(state(401, estop=True))  # ... then it reported it
    loop.on_state(state(402))  # both flags must be clear: still held
    loop.set_estop(False)
    after = loop.on_state(state(403))
    stand_feet = robot.foot_positions_body(np.array(PARAMS.stand.joint_angles_rad))
    assert np.abs(np.array(after.phase.foot_target_body_m).reshape(4, 3) - stand_feet).max() < 0.01


def test_gait_requests(robot: RobotModel) -> None:
    assert command_of(GaitCommand(gait="trot", vx_m_s=0.2, stand=True)) == Command()
    assert command_of(GaitCommand(gait="stand", vx_m_s=0.2)) == Command()
    assert command_of(GaitCommand(gait="cat", vx_m_s=0.1, yaw_rate_rad_s=0.2)) == Command(
        "cat", 0.1, 0.0, 0.2
    )
    loop = make(robot, "stand", 0.0)
    with pytest.raises(ValueError, match="unknown gait"):
        loop.request(GaitCommand(gait="pronk"))
    loop.request(GaitCommand(gait="cat", vx_m_s=0.1))
    for tick in range(400):
        reply = loop.on_state(state(tick))
    assert reply.phase.gait == "cat"
