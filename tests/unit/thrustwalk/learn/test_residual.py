"""The residual formula's frame and sign: synthetic frames, then the real simulator.

ω̇_res = I⁻¹ Σ_i d_i × F_i in the BODY frame, with the plant's ground-truth forces (world
frame, rotated into the body) and d_i from the CoM to the contact point. In the simulator the
measured residual ω̇_true - ω̇_nominal must match it: standing (legs still, so the base's
angular acceleration is the whole body's) with the thrusters on, the feet's friction is
what opposes the thrust's roll torque.
"""

from __future__ import annotations

import msgspec
import numpy as np
import pytest

from shared.features import contact_lever_arms, world_to_body
from shared.messages import RobotState
from shared.rotations import quat_to_matrix
from shared.thrust_model import drag_coefficients_m, torque_per_thrust
from tests.unit.crd_helpers import random_state, robot, stack
from thrustwalk.learn.dataset import build_samples
from thrustwalk.learn.residual_error import oracle_residual


@pytest.mark.parametrize("seed", range(3))
def test_body_frame_formula_equals_world_frame_physics(seed: int) -> None:
    """I_B⁻¹ Σ d_B × R^T F_W == R^T (I_W⁻¹ Σ d_W × F_W) for a tilted, yawed base."""
    rng = np.random.default_rng(seed)
    s = random_state(rng)
    model, params = robot()
    kin = model.kinematics(np.asarray(s.joint_pos_rad))
    rot = quat_to_matrix(s.base_quat_xyzw)
    f_world = np.reshape(s.foot_force_world_n or (), (4, 3))
    d_body = contact_lever_arms(s, kin, params.contact.foot_radius_m)
    body = np.linalg.solve(kin.inertia_kg_m2, np.cross(d_body, world_to_body(s, f_world)).sum(0))
    inertia_world = rot @ kin.inertia_kg_m2 @ rot.T
    world = np.linalg.solve(inertia_world, np.cross(d_body @ rot.T, f_world).sum(0))
    np.testing.assert_allclose(body, rot.T @ world, rtol=1e-10, atol=1e-10)


def test_sign_a_lateral_force_below_the_com_rolls_the_right_way() -> None:
    """+y force at a foot below the CoM: torque about x = d_y F_z - d_z F_y > 0 (left up)."""
    d = np.array([0.0, 0.0, -0.45])
    f = np.array([0.0, 10.0, 0.0])
    assert np.cross(d, f)[0] == pytest.approx(4.5)


def test_matches_the_simulator_while_standing_with_thrust() -> None:
    from services.sim.plant import Plant  # noqa: PLC0415 (pybullet only for this test)

    cfg = stack()
    model, params = robot()
    plant = Plant(cfg)
    try:
        cf = params.thruster.c_f_n_s2_per_rad2
        states = [plant.state]
        for k in range(400):
            thrust = np.array([6.0, 0.0, 6.0, 0.0]) if k >= 100 else np.zeros(4)
            states.append(plant.step(plant.stand_rad, np.sqrt(thrust / cf)))
    finally:
        plant.close()
    # against the paper's free-body (CoM) nominal, whose roll torque friction cancels
    data_cfg = msgspec.structs.replace(cfg.crd.data, moment_reference="com")
    s = build_samples(states, model, params, data_cfg, cfg.rates.control_dt_s)
    window = slice(200, 399)  # after the rotor spin-up: steady thrust, feet holding
    measured = s.target[window]
    predicted = oracle_residual(s)
    assert predicted is not None
    predicted = predicted[window]
    # The residual is large: friction cancels most of the left props' roll torque ...
    assert measured[:, 0].mean() < -2.0
    assert s.ang_acc_nominal[window, 0].mean() > 2.0
    # ... and I⁻¹ Σ d_i × F_i with the true contact forces explains it, sign and size.
    err = np.sqrt(np.mean((measured - predicted) ** 2, axis=0))
    scale = np.sqrt(np.mean(measured**2, axis=0))
    assert err[0] < 0.1 * scale[0]
    assert np.all(err < 0.1 * scale.max())


def _stepping_states(n: int) -> list[RobotState]:
    """Open-loop trot-like leg lifts (no fall, feet only on the ground), thrust on."""
    from services.sim.plant import Plant  # noqa: PLC0415 (pybullet only for this test)

    _, params = robot()
    plant = Plant(stack())
    try:
        speed = np.sqrt(np.array([4.0, 1.0, 4.0, 1.0]) / params.thruster.c_f_n_s2_per_rad2)
        states = [plant.state]
        for k in range(n):
            q = plant.stand_rad.copy()
            for leg in range(4):
                phase = 2 * np.pi * 2.0 * k / 500 + (0.0 if leg in (0, 3) else np.pi)
                lift = 0.08 * max(0.0, float(np.sin(phase)))
                q[3 * leg + 1] += lift
                q[3 * leg + 2] -= 2 * lift
            states.append(plant.step(q, speed))
        return states
    finally:
        plant.close()


def test_while_stepping_contact_torques_are_the_whole_body_momentum_rate() -> None:
    """Σ (p_i - c) × F_i (+ thrust, drag) = dL_G/dt of the WHOLE body (Pinocchio centroidal
    momentum from q, v), world frame: the forces, lever arms, frames and signs are right while
    the legs move. The base's own ω̇ differs from I⁻¹ of it by the legs' relative momentum,
    which is why the CRD must learn apparent forces (models/README.md)."""
    import pinocchio as pin  # noqa: PLC0415

    model, params = robot()
    pm = model.pinocchio_model
    pd = pm.createData()
    drag = drag_coefficients_m(params.thruster)
    states = _stepping_states(400)

    def momentum(s: RobotState) -> tuple[np.ndarray, np.ndarray]:
        rot = quat_to_matrix(s.base_quat_xyzw)
        q = np.concatenate([s.base_pos_m, s.base_quat_xyzw, s.joint_pos_rad])
        v = np.concatenate(
            [rot.T @ np.asarray(s.base_lin_vel_m_s), s.base_ang_vel_rad_s, s.joint_vel_rad_s]
        )
        pin.computeCentroidalMomentum(pm, pd, q, v)
        return np.array(pd.hg.angular), np.array(pd.com[0])

    def torque_world(s: RobotState, com: np.ndarray) -> np.ndarray:
        rot = quat_to_matrix(s.base_quat_xyzw)
        kin = model.kinematics(np.asarray(s.joint_pos_rad))
        lever = contact_lever_arms(s, kin, params.contact.foot_radius_m) @ rot.T  # B -> W
        lever += np.asarray(s.base_pos_m) + rot @ kin.com_m - com
        tau = np.cross(lever, np.reshape(s.foot_force_world_n or (), (4, 3))).sum(0)
        thrust = rot @ torque_per_thrust(kin, drag) @ np.asarray(s.thrust_n)
        return np.asarray(tau + thrust)

    h = [momentum(s) for s in states]
    rate = np.array([(h[k + 1][0] - h[k][0]) * 500 for k in range(len(h) - 1)])[100:]
    tau = np.array([torque_world(states[k + 1], h[k + 1][1]) for k in range(len(h) - 1)])[100:]
    err = np.sqrt(np.mean((rate - tau) ** 2, axis=0))
    size = np.sqrt(np.mean(rate**2, axis=0))
    assert np.all(size > 0.3)  # the legs really move the momentum
    assert np.all(err < 0.05 * size), (err, size)
