"""The nominal thrust model and the structured condensed QP against the textbook construction."""

from __future__ import annotations

from dataclasses import replace
from functools import cache

import numpy as np
import numpy.typing as npt
import pytest
import scipy.sparse as sp

from services.mpc.condense import condense, discrete_matrices
from services.mpc.model import CondensedModel, PredictionInputs, euler_rate_matrix
from shared.config import load_stack
from shared.config.mpc import MpcWeights
from shared.config.robot import RobotParams, load_robot_params
from shared.robot import Kinematics, RobotModel
from shared.thrust_model import (
    ang_acc_per_thrust,
    continuous_input_matrix,
    drag_coefficients_m,
    nominal_ang_acc,
    torque_per_thrust,
)

FloatArray = npt.NDArray[np.float64]
LEFT, RIGHT = [0, 2], [1, 3]  # FL, RL / FR, RR


@cache
def robot() -> tuple[RobotModel, RobotParams]:
    cfg = load_stack()
    params = load_robot_params(cfg.path(cfg.robot_model))
    return RobotModel.load(params.urdf_path(cfg.path(""))), params


def stand_kinematics() -> Kinematics:
    model, params = robot()
    return model.kinematics(np.asarray(params.stand.joint_angles_rad, dtype=np.float64))


def random_inputs(rng: np.random.Generator) -> PredictionInputs:
    return PredictionInputs(
        acc_per_thrust=rng.normal(size=(3, 4)),
        euler_rate=euler_rate_matrix(rng.normal(size=3) * 0.3),
        theta0_rad=rng.normal(size=3) * 0.1,
        omega0_rad_s=rng.normal(size=3),
        thrust0_n=rng.uniform(0.0, 20.0, 4),
        residual_rad_s2=rng.normal(size=3) * 5.0,
        thrust_prev_n=rng.uniform(0.0, 20.0, 4),
        theta_ref_rad=np.array([0.0, 0.0, 0.4]),
    )


def test_left_props_roll_the_free_body_left_side_up() -> None:
    """About the CoM (props below it): left props (+y) give +roll, right props -roll."""
    b = torque_per_thrust(stand_kinematics())
    assert np.all(b[0, LEFT] > 0.05) and np.all(b[0, RIGHT] < -0.05)
    np.testing.assert_allclose(b[0, LEFT], -b[0, RIGHT], rtol=1e-6)


def test_about_the_ground_the_roll_signs_flip() -> None:
    """Pinned at the feet's ground contact (props above it): left props give -roll."""
    kin = stand_kinematics()
    model, params = robot()
    pivot = kin.feet_m.mean(axis=0) - np.array([0.0, 0.0, params.contact.foot_radius_m])
    m = ang_acc_per_thrust(kin, None, pivot, model.total_mass_kg)
    assert np.all(m[0, LEFT] < 0.0) and np.all(m[0, RIGHT] > 0.0)


def test_nominal_acc_is_linear_in_thrust_and_bc_stacks_it() -> None:
    kin = stand_kinematics()
    _, params = robot()
    drag = drag_coefficients_m(params.thruster)
    f = np.array([3.0, 0.0, 7.0, 1.0])
    acc = nominal_ang_acc(kin, f, drag)
    by_hand = np.linalg.solve(
        kin.inertia_kg_m2,
        sum(
            np.cross(kin.props_m[i] - kin.com_m, f[i] * kin.prop_axes[i])
            + drag[i] * f[i] * kin.prop_axes[i]
            for i in range(4)
        ),
    )
    np.testing.assert_allclose(acc, by_hand, atol=1e-12)
    b_c = continuous_input_matrix(kin, drag)
    np.testing.assert_array_equal(b_c[:3], 0.0)
    np.testing.assert_allclose(b_c[3:] @ f, acc, atol=1e-12)
    with pytest.raises(ValueError, match="shape"):
        nominal_ang_acc(kin, np.zeros(3))


def test_euler_rate_map_is_identity_when_level() -> None:
    np.testing.assert_allclose(euler_rate_matrix(np.array([0.0, 0.0, 1.2])), np.eye(3))


def with_lateral(x: PredictionInputs, rng: np.random.Generator) -> PredictionInputs:
    """``x`` with a lateral input row L and a body-y velocity."""
    return replace(
        x, lateral_acc_per_thrust=rng.normal(size=4) * 0.15, lateral_vel0_m_s=rng.normal()
    )


@pytest.mark.parametrize(
    ("lag", "blocks", "lateral"),
    [
        (None, None, 0.0),
        (0.05, None, 0.0),
        (0.05, (1, 2, 4), 0.0),
        (None, (3, 1, 3), 0.0),
        (None, None, 40.0),
        (0.05, (1, 2, 4), 40.0),
    ],
)
def test_structured_problem_equals_textbook_condensing(
    lag: float | None, blocks: tuple[int, ...] | None, lateral: float
) -> None:
    """P, q, OSQP's upper-triangular Px and the prediction all match A_qp/B_qp condensing,
    with and without the lateral velocity state."""
    rng = np.random.default_rng(3)
    w = MpcWeights(angle=(900.0, 30.0, 5.0), rate=(11.0, 0.7, 0.3), thrust=2e-3,
                   thrust_rate=5e-3, thrust_bias_n=1.5, terminal_scale=4.0,
                   lateral_velocity=lateral)  # fmt: skip
    model = CondensedModel(7, 0.01, w, lag, blocks)
    nx = 7 if lateral else 6
    for _ in range(3):
        x = random_inputs(rng)
        x = with_lateral(x, rng) if lateral else x
        ref = condense(model, x)
        terms = model.input_terms(x)
        p = model.hessian_dense(terms.w_theta, terms.w_omega)
        np.testing.assert_allclose(p, ref.p, rtol=1e-12, atol=1e-14 * np.abs(ref.p).max())
        q = model.gradient(x)
        np.testing.assert_allclose(q, ref.q, rtol=1e-12, atol=1e-13 * np.abs(ref.q).max())
        px = model.hessian_upper_values(terms.w_theta, terms.w_omega)
        upper = sp.csc_matrix(
            (px, model.csc_indices, model.csc_indptr), shape=(model.n_vars, model.n_vars)
        )
        np.testing.assert_allclose(upper.toarray(), np.triu(ref.p), atol=1e-14)
        v = rng.uniform(0.0, 10.0, model.n_vars)
        theta, omega = model.predict(x, v)
        states = (ref.x_free + ref.b_u @ v).reshape(-1, nx)
        np.testing.assert_allclose(theta, states[:, :3], atol=1e-12)
        np.testing.assert_allclose(omega, states[:, 3:], atol=1e-12)


def test_lateral_velocity_follows_the_free_body_recursion() -> None:
    """v_{k+1} = v_k + Δt L f_k (no lag, no blocking); the angular prediction is unchanged."""
    rng = np.random.default_rng(11)
    dt, h = 0.01, 6
    model = CondensedModel(h, dt, MpcWeights(lateral_velocity=30.0))
    angular = CondensedModel(h, dt, MpcWeights(lateral_velocity=0.0))
    x = with_lateral(random_inputs(rng), rng)
    v = rng.uniform(0.0, 10.0, model.n_vars)
    theta, omega = model.predict(x, v)
    assert omega.shape == (h, 4)
    assert x.lateral_acc_per_thrust is not None
    lateral = x.lateral_vel0_m_s + dt * np.cumsum(v.reshape(h, 4) @ x.lateral_acc_per_thrust)
    np.testing.assert_allclose(omega[:, 3], lateral, atol=1e-12)
    theta_a, omega_a = angular.predict(x, v)
    np.testing.assert_allclose(theta, theta_a, atol=1e-12)
    np.testing.assert_allclose(omega[:, :3], omega_a, atol=1e-12)


def test_lateral_weight_needs_its_input_row() -> None:
    model = CondensedModel(3, 0.01, MpcWeights(lateral_velocity=1.0))
    x = random_inputs(np.random.default_rng(0))
    with pytest.raises(ValueError, match="lateral_acc_per_thrust"):
        model.gradient(x)


def test_discretisation_is_euler_forward() -> None:
    """A_d = I + A_c Δt with θ̇ = T ω, B_d = B_c Δt; the residual adds Δt·ω̇_res to ω only."""
    x = random_inputs(np.random.default_rng(0))
    a_d, b_d = discrete_matrices(x, 0.01)
    np.testing.assert_allclose(a_d[:3, 3:], 0.01 * x.euler_rate)
    np.testing.assert_allclose(a_d[3:, 3:], np.eye(3))
    np.testing.assert_allclose(b_d[3:], 0.01 * x.acc_per_thrust)
    model = CondensedModel(1, 0.01, MpcWeights(lateral_velocity=0.0))
    theta, omega = model.free_response(x)
    # without a motor lag f₀ does not act; with V = 0 only ω₀ and the residual move ω
    np.testing.assert_allclose(omega[0], x.omega0_rad_s + 0.01 * x.residual_rad_s2)
    np.testing.assert_allclose(theta[0], x.theta0_rad + 0.01 * x.euler_rate @ x.omega0_rad_s)


def test_decaying_residual_matches_the_step_recursion() -> None:
    """With a residual time constant, ω_{k+1} = ω_k + Δt(M f_k + ρ_k a), ρ_k = e^{-kΔt/τ}."""
    rng = np.random.default_rng(5)
    dt, h, tau = 0.01, 9, 0.03
    model = CondensedModel(h, dt, MpcWeights(lateral_velocity=0.0), residual_time_constant_s=tau)
    held = CondensedModel(h, dt, MpcWeights(lateral_velocity=0.0))
    x = random_inputs(rng)
    v = rng.uniform(0.0, 10.0, model.n_vars)
    theta, omega = model.predict(x, v)
    th, om = x.theta0_rad.copy(), x.omega0_rad_s.copy()
    u = v.reshape(h, 4)
    for k in range(h):
        th = th + dt * x.euler_rate @ om
        om = om + dt * (x.acc_per_thrust @ u[k] + np.exp(-k * dt / tau) * x.residual_rad_s2)
        np.testing.assert_allclose(theta[k], th, atol=1e-12)
        np.testing.assert_allclose(omega[k], om, atol=1e-12)
    # held (the paper's) differs, and only through the residual
    assert not np.allclose(held.predict(x, v)[1], omega)
    x0 = replace(x, residual_rad_s2=np.zeros(3))
    np.testing.assert_allclose(held.predict(x0, v)[1], model.predict(x0, v)[1], atol=1e-12)


@pytest.mark.parametrize(("blocks", "lateral"), [(None, 0.0), ((1, 2, 4), 40.0)])
def test_solve_side_shortcuts_give_the_same_bits(
    blocks: tuple[int, ...] | None, lateral: float
) -> None:
    """predict_attitude from gradient_and_z's Z_θ is predict's Θ, and P written into a reused
    buffer is hessian_dense's, bit for bit."""
    rng = np.random.default_rng(5)
    w = MpcWeights(angle=(900.0, 30.0, 5.0), rate=(11.0, 0.7, 0.3), thrust=2e-3,
                   thrust_rate=5e-3, lateral_velocity=lateral)  # fmt: skip
    model = CondensedModel(7, 0.01, w, 0.05, blocks)
    buffer = np.full((model.n_vars, model.n_vars), np.nan)
    for _ in range(5):
        x = random_inputs(rng)
        x = with_lateral(x, rng) if lateral else x
        terms = model.input_terms(x)
        q, z_theta = model.gradient_and_z(x, terms)
        assert q.tobytes() == model.gradient(x).tobytes()
        v = rng.uniform(0.0, 10.0, model.n_vars)
        theta = model.predict_attitude(z_theta, x.theta_ref_rad, terms.tm, v)
        assert theta.tobytes() == model.predict(x, v)[0].tobytes()
        p = model.hessian_dense(terms.w_theta, terms.w_omega)
        got = model.hessian_dense(terms.w_theta, terms.w_omega, out=buffer)
        assert got is buffer and got.tobytes() == p.tobytes()
