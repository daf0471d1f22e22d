"""The 24-d per-leg feature layout: slots, frames, round trip, mirror symmetry, lever arms."""

from __future__ import annotations

import numpy as np
import pytest

from shared.features import (
    FEATURE_NAMES,
    FEATURE_SLOTS,
    FORCE_MIRROR_SIGNS,
    MIRROR_SIGNS,
    N_FEATURES,
    contact_lever_arms,
    leg_features,
    unpack_leg_features,
    world_to_body,
)
from shared.messages import RobotState
from shared.robot import FloatArray, Kinematics, RobotModel
from shared.rotations import quat_to_matrix
from tests.unit.crd_helpers import quat_from_rpy, random_state, robot

FR_FROM_FL = 1  # leg index of FL's mirror twin
SIGN_XZ = np.array([1.0, -1.0, 1.0])


def test_layout_is_24_contiguous_named_slots() -> None:
    assert N_FEATURES == 24 == len(FEATURE_NAMES) == MIRROR_SIGNS.size
    starts = [sl.start for sl, _ in FEATURE_SLOTS.values()]
    stops = [sl.stop for sl, _ in FEATURE_SLOTS.values()]
    assert starts[0] == 0 and stops[-1] == 24 and starts[1:] == stops[:-1]


@pytest.mark.parametrize("seed", range(5))
def test_round_trip_every_slot_from_its_source(seed: int) -> None:
    """Features built from a state unpack back to the state's fields and the robot's FK."""
    rng = np.random.default_rng(seed)
    s = random_state(rng)
    model, _ = robot()
    kin = model.kinematics(np.asarray(s.joint_pos_rad))
    feats = leg_features(s, kin)
    assert feats.shape == (4, 24)
    rot = quat_to_matrix(s.base_quat_xyzw)
    for leg in range(4):
        slots = unpack_leg_features(feats[leg])
        np.testing.assert_array_equal(slots["joint_pos"], s.joint_pos_rad[3 * leg : 3 * leg + 3])
        np.testing.assert_array_equal(slots["joint_vel"], s.joint_vel_rad_s[3 * leg : 3 * leg + 3])
        np.testing.assert_allclose(slots["foot_pos"], kin.feet_m[leg])
        np.testing.assert_allclose(slots["prop_pos"], kin.props_m[leg])
        np.testing.assert_array_equal(slots["roll_pitch"], s.base_rpy_rad[:2])
        np.testing.assert_array_equal(slots["ang_vel"], s.base_ang_vel_rad_s)
        np.testing.assert_allclose(rot @ slots["lin_vel"], s.base_lin_vel_m_s, atol=1e-12)
        assert slots["thrust"][0] == s.thrust_n[leg]
        np.testing.assert_array_equal(
            slots["joint_torque"], s.joint_torque_nm[3 * leg : 3 * leg + 3]
        )


def test_quaternion_matches_zyx_euler() -> None:
    roll, pitch, yaw = 0.3, -0.2, 1.1
    rx = np.array([[1, 0, 0], [0, np.cos(roll), -np.sin(roll)], [0, np.sin(roll), np.cos(roll)]])
    ry = np.array(
        [[np.cos(pitch), 0, np.sin(pitch)], [0, 1, 0], [-np.sin(pitch), 0, np.cos(pitch)]]
    )
    rz = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]])
    np.testing.assert_allclose(quat_to_matrix(quat_from_rpy(roll, pitch, yaw)), rz @ ry @ rx)


@pytest.mark.parametrize("seed", range(5))
def test_mirror_signs_are_the_robot_symmetry(seed: int) -> None:
    """FR at the mirrored joint angles is FL's reflection (y -> -y): feet and props."""
    rng = np.random.default_rng(seed)
    model, _ = robot()
    q = np.asarray(random_state(rng).joint_pos_rad)
    q_m = q.copy()
    q_m[3:6] = q[0:3] * MIRROR_SIGNS[0:3]
    kin, kin_m = model.kinematics(q), model.kinematics(q_m)
    np.testing.assert_allclose(kin_m.feet_m[FR_FROM_FL], kin.feet_m[0] * SIGN_XZ, atol=1e-9)
    np.testing.assert_allclose(kin_m.props_m[FR_FROM_FL], kin.props_m[0] * SIGN_XZ, atol=1e-9)
    np.testing.assert_allclose(MIRROR_SIGNS[6:9], SIGN_XZ)
    # a joint's torque is about the same axis as its angle, so it mirrors like the angle
    torque = FEATURE_SLOTS["joint_torque"][0]
    np.testing.assert_array_equal(MIRROR_SIGNS[torque], MIRROR_SIGNS[0:3])
    np.testing.assert_allclose(FORCE_MIRROR_SIGNS, SIGN_XZ)


def test_lever_arms_reach_the_ground_contact_point() -> None:
    """d_i = foot centre - CoM, moved down by the foot radius along WORLD z (tilted base)."""
    rng = np.random.default_rng(7)
    s = random_state(rng)
    model, params = robot()
    kin = model.kinematics(np.asarray(s.joint_pos_rad))
    r = params.contact.foot_radius_m
    d = contact_lever_arms(s, kin, r)
    rot = quat_to_matrix(s.base_quat_xyzw)
    expected_world = rot @ (kin.feet_m - kin.com_m).T - np.array([[0.0], [0.0], [r]])
    np.testing.assert_allclose(d, (rot.T @ expected_world).T, atol=1e-12)
    np.testing.assert_allclose(world_to_body(s, expected_world.T), d, atol=1e-12)


def _slot_features(s: RobotState, kin: Kinematics) -> FloatArray:
    """leg_features written slot by slot with whole-array numpy (the reference)."""
    out = np.empty((4, 24))
    out[:, 0:3] = np.reshape(s.joint_pos_rad, (4, 3))
    out[:, 3:6] = np.reshape(s.joint_vel_rad_s, (4, 3))
    out[:, 6:9] = kin.feet_m
    out[:, 9:12] = kin.props_m
    out[:, 12:14] = s.base_rpy_rad[:2]
    out[:, 14:17] = s.base_ang_vel_rad_s
    out[:, 17:20] = quat_to_matrix(s.base_quat_xyzw).T @ np.asarray(s.base_lin_vel_m_s)
    out[:, 20] = s.thrust_n
    out[:, 21:24] = np.reshape(s.joint_torque_nm, (4, 3))
    return out


def _frame_kinematics(model: RobotModel, q: FloatArray) -> tuple[FloatArray, ...]:
    """Feet, props and prop axes from the per-frame accessors (the reference)."""
    return model.foot_positions_body(q), model.prop_positions_body(q), model.prop_axes_body(q)


@pytest.mark.parametrize("seed", range(20))
def test_features_lever_arms_and_kinematics_equal_their_references_bit_for_bit(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    s = random_state(rng)
    model, _ = robot()
    q = np.asarray(s.joint_pos_rad)
    kin = model.kinematics(q)
    for got, want in zip(
        (kin.feet_m, kin.props_m, kin.prop_axes), _frame_kinematics(model, q), strict=True
    ):
        assert got.shape == (4, 3) and got.flags.c_contiguous and not got.flags.writeable
        np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(kin.inertia_kg_m2, model.inertia_body(q))
    feats = leg_features(s, kin)
    assert feats.dtype == np.float64 and feats.flags.c_contiguous
    np.testing.assert_array_equal(feats, _slot_features(s, kin))
    radius = 0.02
    rot = quat_to_matrix(s.base_quat_xyzw)
    want = kin.feet_m - kin.com_m + radius * -rot[2, :]
    np.testing.assert_array_equal(contact_lever_arms(s, kin, radius), want)
