"""The gait core (services/gait/controller.py) on a scripted observation stream (no plant)."""

from __future__ import annotations

from pathlib import Path

import msgspec
import numpy as np
import numpy.typing as npt
import pytest

from services.gait.command import Command
from services.gait.controller import GaitController, GaitOutput, Observation
from shared.config import load_stack
from shared.config.gait import GaitConfig
from shared.config.robot import load_robot_params
from shared.layout import JOINTS_PER_LEG, LEG_SIDE
from shared.robot import RobotModel

FloatArray = npt.NDArray[np.float64]
CFG = load_stack()
PARAMS = load_robot_params(CFG.path(CFG.robot_model))
STAND = np.array(PARAMS.stand.joint_angles_rad)
DT = 1.0 / CFG.rates.control_hz
KNEE = JOINTS_PER_LEG.index("knee")


@pytest.fixture(scope="module")
def robot() -> RobotModel:
    return RobotModel.load(PARAMS.urdf_path(Path(CFG.configs_dir)))


def make(robot: RobotModel, gait: GaitConfig = CFG.gait) -> GaitController:
    return GaitController(robot, PARAMS, gait)


def obs(
    t: float, vx: float = 0.0, rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
) -> Observation:
    return Observation(t, np.array(rpy), np.array([vx, 0.0, 0.0]), np.zeros(3))


def run(ctl: GaitController, t0: float, seconds: float) -> list[GaitOutput]:
    """Step for ``seconds``; the 'plant' moves at the velocity the gait commands (W = yaw frame)."""
    outs: list[GaitOutput] = []
    vx = float(ctl.last_output.cmd_vel[0])
    for k in range(round(seconds / DT)):
        outs.append(ctl.step(obs(t0 + k * DT, vx)))
        vx = float(outs[-1].cmd_vel[0])
    return outs


def test_stand_holds_the_nominal_pose(robot: RobotModel) -> None:
    ctl = make(robot)
    outs = run(ctl, 0.0, 1.0)
    for out in outs:
        assert out.gait == "stand"
        assert out.stance.all() and not out.phase.any()
        np.testing.assert_allclose(out.q_ik_rad, STAND, atol=1e-3)
    # z: the stand pose's feet are 0.04 mm off the nominal height, which the gait slews to
    np.testing.assert_allclose(outs[-1].foot_targets_m, robot.foot_positions_body(STAND), atol=1e-4)


def test_servo_feedforward_pushes_against_the_load(robot: RobotModel) -> None:
    out = make(robot).step(obs(0.0))
    offset = (out.q_rad - out.q_ik_rad).reshape(4, 3)
    assert np.all(offset[:, KNEE] > 0.01)  # the load bends the knee (-): command it straighter
    assert np.all(np.abs(offset) < CFG.gait.max_ff_offset_rad)
    plain = make(robot, msgspec.structs.replace(CFG.gait, servo_feedforward=False))
    out = plain.step(obs(0.0))
    np.testing.assert_array_equal(out.q_rad, out.q_ik_rad)


def test_trot_starts_after_the_delay_with_the_diagonal_pattern(robot: RobotModel) -> None:
    ctl = make(robot)
    ctl.request(Command("trot", 0.3))
    outs = run(ctl, 0.0, 2.0)
    t = np.arange(len(outs)) * DT
    before = [o for o, ti in zip(outs, t, strict=True) if ti < CFG.gait.start_delay_s]
    assert all(o.gait == "stand" and o.stance.all() for o in before)
    walking = outs[len(before) :]
    assert all(o.gait == "trot" for o in walking)
    assert walking[1].stance.tolist() == [True, False, False, True]
    assert any(o.stance.tolist() == [False, True, True, False] for o in walking)
    assert all(o.reachable.all() for o in outs)
    assert walking[-1].cmd_vel[0] == pytest.approx(0.3)  # ramped up within 0.6 s


def test_stance_feet_move_back_at_the_commanded_speed(robot: RobotModel) -> None:
    ctl = make(robot)
    ctl.request(Command("trot", 0.3))
    outs = run(ctl, 0.0, 3.0)
    a, b = outs[-60], outs[-59]
    both = a.stance & b.stance
    dx = (b.foot_targets_m[both, 0] - a.foot_targets_m[both, 0]) / DT
    # v_feet = v_d + stance_speed_gain (v_d - v) with v = v_d here
    np.testing.assert_allclose(dx, -0.3, atol=1e-3)


def test_switches_wait_for_a_cycle_boundary(robot: RobotModel) -> None:
    ctl = make(robot)
    ctl.request(Command("trot", 0.2))
    t = 0.0
    run(ctl, t, 1.13)  # mid-cycle
    t += 1.13
    ctl.request(Command("cat", 0.2))
    names = []
    phases = []
    for k in range(400):
        out = ctl.step(obs(t + k * DT, 0.2))
        names.append(out.gait)
        phases.append(out.phase[0])
    first_cat = names.index("cat")
    assert first_cat > 0 and all(n == "trot" for n in names[:first_cat])
    assert phases[first_cat] < 0.01  # the new gait starts at phase 0 (FL just touched down)
    assert phases[first_cat - 1] > 0.99


def _max_step(outs: list[GaitOutput]) -> tuple[float, float]:
    """Largest per-tick joint-target step [rad] and foot-target second difference [m]."""
    q = np.array([o.q_rad for o in outs])
    f = np.array([o.foot_targets_m for o in outs])
    return float(np.abs(np.diff(q, axis=0)).max()), float(np.abs(np.diff(f, 2, axis=0)).max())


def test_gait_and_velocity_switches_do_not_jump(robot: RobotModel) -> None:
    """Across switches, joint targets step per tick no more than in a steady trot at the
    fastest speed of the script (0.4 m/s), and foot targets never jump.

    A foot jump of d metres shows as a second difference of at least d minus the smooth
    curvature, which is 0.21 mm at most in the steady trot, so 2x that catches any jump above
    0.64 mm wherever in the cycle it falls (the first-difference bound let 2.2 mm pass where
    a foot is still). Nor could the first difference keep its 1.2x bound: the swing that
    brings a fast trot to a stop travels farther than a steady one, and at 3 Hz it moves 1.25x
    faster, without any discontinuity."""
    ctl = make(robot)
    ctl.request(Command("trot", 0.4))
    steady = run(ctl, 0.0, 3.0)
    t, outs = 3.0, []
    script = [
        (3.0, Command("cat", 0.2)),
        (3.0, Command("trot", 0.1, 0.05, 0.3)),
        (3.0, Command("trot", 0.4)),
        (3.0, Command()),
        (3.0, Command("cat", 0.0)),
        (2.0, Command("trot", 0.3)),
    ]
    for seconds, cmd in script:
        ctl.request(cmd)
        outs += run(ctl, t, seconds)
        t += seconds
    dq_steady, df_steady = _max_step(steady[-750:])
    dq, df = _max_step(outs)
    assert dq < 1.2 * dq_steady, (dq, dq_steady)
    assert df < 2.0 * df_steady, (df, df_steady)
    assert {o.gait for o in outs} == {"trot", "cat", "stand"}
    assert all(np.isfinite(o.q_rad).all() for o in outs)


def test_stand_request_stops_on_the_stand_footprint(robot: RobotModel) -> None:
    ctl = make(robot)
    ctl.request(Command("trot", 0.3))
    run(ctl, 0.0, 3.0)
    ctl.request(Command())
    outs = run(ctl, 3.0, 3.0)
    assert outs[-1].gait == "stand" and outs[-1].stance.all()
    stand_feet = robot.foot_positions_body(STAND)
    np.testing.assert_allclose(outs[-1].foot_targets_m[:, :2], stand_feet[:, :2], atol=5e-3)
    last = [o.gait for o in outs].index("stand")
    assert all(o.gait == "stand" for o in outs[last:])


def test_cat_walks_on_a_narrow_footprint(robot: RobotModel) -> None:
    ctl = make(robot)
    ctl.request(Command("cat", 0.0))
    outs = run(ctl, 0.0, 4.0)
    y = outs[-1].foot_targets_m[:, 1]
    np.testing.assert_allclose(y, np.array(LEG_SIDE) * CFG.gait.gaits["cat"].foot_y_m, atol=2e-3)
    assert outs[-1].gait == "cat" and all(o.reachable.all() for o in outs)


def test_heading_hold_turns_back_toward_the_start_heading(robot: RobotModel) -> None:
    ctl = make(robot)
    ctl.request(Command("trot", 0.0))
    run(ctl, 0.0, 1.0)
    a = ctl.step(obs(1.0, rpy=(0.0, 0.0, 0.0)))
    b = ctl.step(obs(1.0 + DT, rpy=(0.0, 0.0, 0.2)))  # the body yawed left by 0.2 rad
    c = ctl.step(obs(1.0 + 2 * DT, rpy=(0.0, 0.0, 0.2)))
    both = b.stance & c.stance & a.stance
    p, q = b.foot_targets_m[both, :2], c.foot_targets_m[both, :2]
    d = q - p
    turn = p[:, 0] * d[:, 1] - p[:, 1] * d[:, 0]  # > 0: feet turn counter-clockwise in B
    assert np.all(turn > 0)


def test_wild_observations_stay_finite_and_within_limits(robot: RobotModel) -> None:
    ctl = make(robot)
    ctl.request(Command("trot", 5.0, -5.0, 9.0))
    rng = np.random.default_rng(1)
    for k in range(1500):
        o = Observation(
            k * DT, rng.uniform(-1.5, 1.5, 3), rng.uniform(-5, 5, 3), rng.uniform(-10, 10, 3)
        )
        out = ctl.step(o)
        assert np.all(np.isfinite(out.q_rad))
        assert np.all(out.q_rad >= robot.joint_lower_rad) and np.all(
            out.q_rad <= robot.joint_upper_rad
        )


def test_unknown_gait_is_refused(robot: RobotModel) -> None:
    with pytest.raises(ValueError, match="unknown gait"):
        make(robot).request(Command("gallop", 1.0))
