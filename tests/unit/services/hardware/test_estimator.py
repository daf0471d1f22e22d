"""The base velocity estimate: leg kinematics with stance weighting, and the IMU filter."""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pytest

from services.hardware.estimator import VelocityFilter, crossover_hz, kinematic_velocity
from shared.config import CONFIGS_DIR
from shared.robot import RobotModel
from shared.rotations import rpy_to_matrix

STAND = np.array([0.0, 0.6981, -1.0530] * 4)


@functools.cache
def model() -> RobotModel:
    return RobotModel.load(Path(CONFIGS_DIR) / "robot" / "husky_beta.urdf")


def test_kinematics_recover_the_base_velocity_from_fixed_feet() -> None:
    m = model()
    rng = np.random.default_rng(3)
    q = STAND + rng.uniform(-0.1, 0.1, 12)
    r_wb = rpy_to_matrix((0.05, -0.03, 0.4))
    v_w, omega_b = np.array([0.3, -0.1, 0.02]), np.array([0.2, -0.1, 0.3])
    feet, jac = m.foot_positions_body(q), m.foot_jacobians_body(q)
    # Feet fixed in W: foot velocity in B = -R^T v - ω × p; solve each leg's joint rates.
    qd = np.concatenate(
        [np.linalg.solve(jac[i], -r_wb.T @ v_w - np.cross(omega_b, feet[i])) for i in range(4)]
    )
    v, w = kinematic_velocity(
        r_wb=r_wb, omega_b=omega_b, feet_b=feet, jacobians=jac, qd=qd, sigma_m=0.01
    )
    assert v == pytest.approx(v_w, abs=1e-9)
    assert w.sum() == pytest.approx(1.0)


def test_a_raised_swing_foot_hardly_counts() -> None:
    m = model()
    q = STAND.copy()
    q[1], q[2] = 1.2, -2.0  # FL lifted
    feet, jac = m.foot_positions_body(q), m.foot_jacobians_body(q)
    qd = np.zeros(12)
    qd[0:3] = 5.0  # the swing leg moves fast; the stance legs are still
    v, w = kinematic_velocity(
        r_wb=np.eye(3), omega_b=np.zeros(3), feet_b=feet, jacobians=jac, qd=qd, sigma_m=0.01
    )
    assert w[0] < 1e-3
    assert np.linalg.norm(v) < 0.01


def test_filter_follows_kinematics_without_drift_and_bias_costs_b_tau() -> None:
    tau, dt, bias = 0.05, 0.002, np.array([0.5, 0.0, 0.0])
    f = VelocityFilter(tau)
    v_true = np.array([0.2, 0.1, 0.0])
    for _ in range(2000):
        out = f.update(v_true, bias, dt)  # the IMU says accelerating, the legs say constant
    assert out - v_true == pytest.approx(bias * tau, abs=1e-9)
    assert crossover_hz(tau) == pytest.approx(3.18, abs=0.01)


def test_filter_takes_fast_changes_from_the_imu() -> None:
    tau, dt = 0.05, 0.002
    f = VelocityFilter(tau)
    f.update(np.zeros(3), None, dt)
    # A 1 m/s step over one tick: the IMU sees it, the kinematics lag (report 0 still).
    out = f.update(np.zeros(3), np.array([1.0 / dt, 0.0, 0.0]), dt)
    assert out[0] > 0.9
    slow = VelocityFilter(tau)
    slow.update(np.zeros(3), None, dt)
    assert slow.update(np.array([1.0, 0, 0]), None, dt)[0] == pytest.approx(dt / (tau + dt))
