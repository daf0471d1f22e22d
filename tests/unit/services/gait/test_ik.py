"""Damped-least-squares IK (services/gait/ik.py) against Pinocchio forward kinematics."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pytest

from services.gait.ik import LegIK
from shared.config.gait import IkConfig
from shared.config.robot import load_robot_params
from shared.layout import N_LEGS
from shared.robot import RobotModel

FloatArray = npt.NDArray[np.float64]
CONFIGS = Path(__file__).resolve().parents[4] / "configs"
PARAMS = load_robot_params(CONFIGS / "robot" / "husky_beta.yaml")
STAND = np.array(PARAMS.stand.joint_angles_rad)
#: The leg's working region: feet at least this far below the hip plane (z of B).
WORKSPACE_Z_MAX_M = -0.10


@pytest.fixture(scope="module")
def robot() -> RobotModel:
    return RobotModel.load(PARAMS.urdf_path(CONFIGS))


@pytest.fixture(scope="module")
def ik(robot: RobotModel) -> LegIK:
    return LegIK(robot, IkConfig(max_iters=100))


def _within_limits(ik: LegIK, q: FloatArray) -> bool:
    q4 = q.reshape(N_LEGS, 3)
    return bool(np.all(q4 >= ik.lower) and np.all(q4 <= ik.upper))


def test_forward_matches_robot_model(ik: LegIK, robot: RobotModel) -> None:
    rng = np.random.default_rng(3)
    for _ in range(10):
        q = rng.uniform(robot.joint_lower_rad, robot.joint_upper_rad)
        np.testing.assert_allclose(ik.forward(q), robot.foot_positions_body(q), atol=1e-12)
        np.testing.assert_allclose(ik.jacobians(q), robot.foot_jacobians_body(q), atol=1e-12)


def test_fk_of_ik_within_1mm_over_the_workspace(ik: LegIK, robot: RobotModel) -> None:
    """Targets = FK of random joint angles within the limits (feet below the hips), solved
    from a cold start at the stand pose."""
    rng = np.random.default_rng(0)
    errors: list[float] = []
    while len(errors) < 400:
        q_true = rng.uniform(robot.joint_lower_rad, robot.joint_upper_rad)
        targets = ik.forward(q_true)
        keep = targets[:, 2] < WORKSPACE_Z_MAX_M
        if not keep.any():
            continue
        res = ik.solve(targets, STAND)
        reached = np.linalg.norm(ik.forward(res.q_rad) - targets, axis=1)
        assert _within_limits(ik, res.q_rad)
        assert np.all(res.reachable[keep]), (q_true, res)
        errors.extend(reached[keep].tolist())
    assert max(errors) < 1e-3
    assert float(np.median(errors)) < 1e-4


def test_warm_start_tracks_a_moving_target_in_few_iterations(ik: LegIK) -> None:
    q = STAND.copy()
    feet0 = ik.forward(STAND)
    for k in range(200):  # a 0.05 m circle in xz at 1 mm per tick
        a = 2 * np.pi * k / 200
        target = feet0 + 0.05 * np.array([np.cos(a) - 1.0, 0.0, np.sin(a)])
        res = ik.solve(target, q)
        assert np.all(res.reachable)
        assert res.iterations <= 4
        q = res.q_rad
    np.testing.assert_allclose(ik.forward(q), target, atol=1e-4)


def _grid_min_distance(ik: LegIK, leg: int, target: FloatArray, n: int = 41) -> float:
    """Brute force: the closest any joint-grid configuration of ``leg`` gets to ``target``."""
    axes = [np.linspace(lo, hi, n) for lo, hi in zip(ik.lower[leg], ik.upper[leg], strict=True)]
    best = np.inf
    q = STAND.copy()
    for combo in itertools.product(*axes[:2]):
        for knee in axes[2]:
            q[3 * leg : 3 * leg + 3] = (*combo, knee)
            best = min(best, float(np.linalg.norm(ik.forward(q)[leg] - target)))
    return best


@pytest.mark.parametrize(
    "offset",
    [
        (0.0, 0.0, -0.30),  # straight down beyond the leg's length
        (0.45, 0.0, 0.0),  # far forward
        (-0.5, 0.0, 0.10),  # far back
        (0.0, 0.45, 0.10),  # far out to the side
        (0.0, -0.45, 0.20),  # across the body, beyond the adduction limit
        (0.3, 0.3, -0.2),  # out of reach diagonally
    ],
)
def test_unreachable_target_gives_closest_pose_and_flag(
    ik: LegIK, offset: tuple[float, float, float]
) -> None:
    """Outside the reachable shell the result is the closest pose (vs a brute-force grid)."""
    leg = 0
    targets = ik.forward(STAND)
    targets[leg] += np.array(offset)
    res = ik.solve(targets, STAND)
    assert np.all(np.isfinite(res.q_rad))
    assert _within_limits(ik, res.q_rad)
    assert not res.reachable[leg]
    assert np.all(res.reachable[1:])
    best = _grid_min_distance(ik, leg, targets[leg], n=25)
    assert res.error_m[leg] <= best + 2e-3, (res.error_m[leg], best)


def test_target_inside_the_inner_boundary_improves_and_flags(ik: LegIK) -> None:
    """Above the hip, closer than the folded leg reaches: the iteration ends in a local
    minimum (the closest pose is NOT guaranteed global here), flagged, finite, within limits."""
    targets = ik.forward(STAND)
    start_error = 0.5
    targets[0] += (0.0, 0.0, start_error)
    res = ik.solve(targets, STAND)
    assert np.all(np.isfinite(res.q_rad)) and _within_limits(ik, res.q_rad)
    assert not res.reachable[0]
    assert res.error_m[0] < start_error


def test_non_finite_targets_never_give_nan(ik: LegIK) -> None:
    targets = ik.forward(STAND)
    targets[1] = (np.nan, 0.0, np.inf)
    res = ik.solve(targets, STAND)
    assert np.all(np.isfinite(res.q_rad))
    assert not res.reachable[1]
    assert np.all(res.reachable[[0, 2, 3]])
    np.testing.assert_allclose(res.q_rad[3:6], STAND[3:6])


def test_warm_start_outside_the_limits_is_clamped(ik: LegIK) -> None:
    q0 = STAND.copy()
    q0[2] = 1.0  # knee beyond its upper limit (0)
    res = ik.solve(ik.forward(STAND), q0)
    assert _within_limits(ik, res.q_rad)
    assert np.all(res.reachable)


def test_reusing_the_last_pass_changes_no_result(robot: RobotModel) -> None:
    """A warm start at the previous answer reuses that answer's Pinocchio pass; a fresh solver
    (nothing to reuse) must give the same bits, Jacobians included."""
    warm, cfg = LegIK(robot, IkConfig()), IkConfig()
    feet0 = warm.forward(STAND)
    q = STAND.copy()
    for k in range(50):
        target = feet0 + 0.002 * k * np.array([1.0, 0.5, -0.5])
        res = warm.solve(target, q)
        fresh = LegIK(robot, cfg).solve(target, q)
        for field in ("q_rad", "reachable", "error_m", "iterations", "jacobians"):
            a, b = getattr(res, field), getattr(fresh, field)
            assert np.asarray(a).tobytes() == np.asarray(b).tobytes(), field
        q = res.q_rad
    assert warm.jacobians(q).tobytes() == LegIK(robot, cfg).jacobians(q).tobytes()
