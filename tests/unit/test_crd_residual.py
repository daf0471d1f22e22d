"""The residual formula's frame and sign: synthetic frames, then the real simulator.

ω̇_res = I⁻¹ Σ_i d_i × F_i in the BODY frame, with the plant's ground-truth forces (world
frame, rotated into the body) and d_i from the CoM to the contact point. In the simulator the
measured residual ω̇_true - ω̇_nominal must match it: standing (legs still, so the base's
angular acceleration is the whole body's) with the thrusters on, the feet's friction is
what opposes the thrust's roll torque.
"""

from __future__ import annotations

import numpy as np
import pytest

from services.crd.dataset import build_samples
from services.crd.evaluate import oracle_residual
from shared.features import contact_lever_arms, quat_to_matrix, world_to_body
from tests.unit.crd_helpers import random_state, robot, stack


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
    s = build_samples(states, model, params, cfg.crd.data, cfg.rates.control_dt_s)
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
