"""RobotModel (Pinocchio) against PyBullet loading the same URDF, and against its own physics."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import msgspec
import numpy as np
import numpy.typing as npt
import pybullet as p
import pytest

from shared.config.robot import RobotParams, load_robot_params
from shared.layout import FOOT_LINKS, JOINT_NAMES, LEG_SIDE, LEGS, N_JOINTS, PROP_LINKS
from shared.robot import RobotModel

FloatArray = npt.NDArray[np.float64]
CONFIGS = Path(__file__).resolve().parents[3] / "configs"
PARAMS_PATH = CONFIGS / "robot" / "husky_beta.yaml"
N_RANDOM = 20


@dataclass
class Bullet:
    """A PyBullet DIRECT client with the robot loaded twice: on a fixed base (``body``, for
    kinematics) and floating (``floating``, for masses: PyBullet zeroes a fixed base's mass)."""

    client: int
    body: int
    floating: int
    joint: dict[str, int]  # joint name -> joint index
    link: dict[str, int]  # child link name -> link index (same as its joint index)

    def set_joints(self, q12: FloatArray) -> None:
        for body in (self.body, self.floating):
            for name, angle in zip(JOINT_NAMES, q12, strict=True):
                p.resetJointState(body, self.joint[name], float(angle), physicsClientId=self.client)

    def links(self) -> list[int]:
        """Every link index, the base (-1) first."""
        return [-1, *range(p.getNumJoints(self.body, physicsClientId=self.client))]

    def base_link_pose(self, body: int | None = None) -> tuple[FloatArray, FloatArray]:
        """World pose (position, 3x3 rotation) of the base LINK frame (not its CoM frame)."""
        body = self.body if body is None else body
        com_pos, com_orn = p.getBasePositionAndOrientation(body, physicsClientId=self.client)
        dyn = p.getDynamicsInfo(body, -1, physicsClientId=self.client)
        inv_pos, inv_orn = p.invertTransform(dyn[3], dyn[4])
        pos, orn = p.multiplyTransforms(com_pos, com_orn, inv_pos, inv_orn)
        return np.array(pos), _rot(orn)

    def link_frame_in_base(self, link: str) -> tuple[FloatArray, FloatArray]:
        """Link frame (worldLinkFrame, not the CoM frame) relative to the base link frame."""
        state = p.getLinkState(
            self.body, self.link[link], computeForwardKinematics=True, physicsClientId=self.client
        )
        base_pos, base_rot = self.base_link_pose()
        pos = base_rot.T @ (np.array(state[4]) - base_pos)
        return pos, base_rot.T @ _rot(state[5])


def _rot(quat_xyzw: tuple[float, ...]) -> FloatArray:
    return np.array(p.getMatrixFromQuaternion(quat_xyzw)).reshape(3, 3)


@pytest.fixture(scope="module")
def params() -> RobotParams:
    return load_robot_params(PARAMS_PATH)


@pytest.fixture(scope="module")
def robot(params: RobotParams) -> RobotModel:
    return RobotModel.load(params.urdf_path(CONFIGS))


@pytest.fixture(scope="module")
def bullet(params: RobotParams) -> Iterator[Bullet]:
    client = p.connect(p.DIRECT)
    urdf = str(params.urdf_path(CONFIGS))
    flags = p.URDF_USE_INERTIA_FROM_FILE  # else PyBullet recomputes inertia from collision shapes
    body = p.loadURDF(urdf, useFixedBase=True, flags=flags, physicsClientId=client)
    floating = p.loadURDF(urdf, useFixedBase=False, flags=flags, physicsClientId=client)
    joints: dict[str, int] = {}
    links: dict[str, int] = {}
    for j in range(p.getNumJoints(body, physicsClientId=client)):
        info = p.getJointInfo(body, j, physicsClientId=client)
        joints[info[1].decode()] = j
        links[info[12].decode()] = j
    yield Bullet(client, body, floating, joints, links)
    p.disconnect(client)


@pytest.fixture(scope="module")
def configs(robot: RobotModel) -> list[FloatArray]:
    rng = np.random.default_rng(20240611)
    return [rng.uniform(robot.joint_lower_rad, robot.joint_upper_rad) for _ in range(N_RANDOM)]


def _stand(params: RobotParams) -> FloatArray:
    return np.array(params.stand.joint_angles_rad)


# ------------------------------------------------------------------------- masses and limits


def test_total_mass_agrees_with_pybullet_and_yaml(
    robot: RobotModel, bullet: Bullet, params: RobotParams
) -> None:
    cid = bullet.client
    total = sum(
        p.getDynamicsInfo(bullet.floating, i, physicsClientId=cid)[0] for i in bullet.links()
    )
    assert robot.total_mass_kg == pytest.approx(total, abs=1e-9)
    assert robot.total_mass_kg == pytest.approx(params.total_mass_kg, abs=1e-9)
    assert 6.1 <= robot.total_mass_kg <= 6.9


def test_joint_limits_agree_with_pybullet_and_params(
    robot: RobotModel, bullet: Bullet, params: RobotParams
) -> None:
    for i, name in enumerate(JOINT_NAMES):
        info = p.getJointInfo(bullet.body, bullet.joint[name], physicsClientId=bullet.client)
        assert info[2] == p.JOINT_REVOLUTE
        assert (robot.joint_lower_rad[i], robot.joint_upper_rad[i]) == pytest.approx(info[8:10])
        assert robot.joint_effort_limit_nm[i] == pytest.approx(info[10])
        assert robot.joint_velocity_limit_rad_s[i] == pytest.approx(info[11])
    assert robot.joint_effort_limit_nm == pytest.approx(params.servo.torque_limits_nm())
    assert robot.joint_velocity_limit_rad_s == pytest.approx(params.servo.speed_limit_rad_s)


def test_foot_spheres_match_params(bullet: Bullet, params: RobotParams) -> None:
    for name in FOOT_LINKS:
        shapes = p.getCollisionShapeData(
            bullet.body, bullet.link[name], physicsClientId=bullet.client
        )
        assert len(shapes) == 1
        assert shapes[0][2] == p.GEOM_SPHERE
        assert shapes[0][3][0] == pytest.approx(params.contact.foot_radius_m)


# ------------------------------------------------------------------------- kinematics


def test_feet_and_props_agree_with_pybullet(
    robot: RobotModel, bullet: Bullet, configs: list[FloatArray]
) -> None:
    for q in configs:
        bullet.set_joints(q)
        feet = robot.foot_positions_body(q)
        props = robot.prop_positions_body(q)
        axes = robot.prop_axes_body(q)
        for leg in range(len(LEGS)):
            foot_pos, _ = bullet.link_frame_in_base(FOOT_LINKS[leg])
            prop_pos, prop_rot = bullet.link_frame_in_base(PROP_LINKS[leg])
            np.testing.assert_allclose(feet[leg], foot_pos, atol=1e-6)
            np.testing.assert_allclose(props[leg], prop_pos, atol=1e-6)
            np.testing.assert_allclose(axes[leg], prop_rot[:, 1], atol=1e-6)


def test_com_and_inertia_agree_with_pybullet(
    robot: RobotModel, bullet: Bullet, configs: list[FloatArray]
) -> None:
    """Composite CoM and inertia assembled by hand from PyBullet's per-link inertial frames."""
    cid, body = bullet.client, bullet.floating
    for q in configs[:5]:
        bullet.set_joints(q)
        base_pos, base_rot = bullet.base_link_pose(body)
        masses, centres, tensors = [], [], []
        for i in bullet.links():
            dyn = p.getDynamicsInfo(body, i, physicsClientId=cid)
            if i < 0:
                pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=cid)
            else:
                state = p.getLinkState(body, i, computeForwardKinematics=True, physicsClientId=cid)
                pos, orn = state[0], state[1]  # CoM (inertial) frame, principal axes
            rot = base_rot.T @ _rot(orn)
            masses.append(dyn[0])
            centres.append(base_rot.T @ (np.array(pos) - base_pos))
            tensors.append(rot @ np.diag(dyn[2]) @ rot.T)
        m = np.array(masses)
        com = (m[:, None] * np.array(centres)).sum(axis=0) / m.sum()
        inertia = np.zeros((3, 3))
        for mi, ci, ti in zip(masses, centres, tensors, strict=True):
            d = ci - com
            inertia += ti + mi * (d @ d * np.eye(3) - np.outer(d, d))
        np.testing.assert_allclose(robot.com_body(q), com, atol=1e-6)
        np.testing.assert_allclose(robot.inertia_body(q), inertia, atol=1e-6)


def test_kinematics_equals_the_single_methods(robot: RobotModel, configs: list[FloatArray]) -> None:
    for q in configs:
        k = robot.kinematics(q)
        np.testing.assert_allclose(k.feet_m, robot.foot_positions_body(q), atol=1e-12)
        np.testing.assert_allclose(k.props_m, robot.prop_positions_body(q), atol=1e-12)
        np.testing.assert_allclose(k.prop_axes, robot.prop_axes_body(q), atol=1e-12)
        np.testing.assert_allclose(k.com_m, robot.com_body(q), atol=1e-12)
        np.testing.assert_allclose(k.inertia_kg_m2, robot.inertia_body(q), atol=1e-12)
        assert not k.feet_m.flags.writeable


def test_foot_jacobian_matches_finite_differences(
    robot: RobotModel, configs: list[FloatArray]
) -> None:
    h = 1e-6
    for q in configs[:8]:
        all_legs = robot.foot_jacobians_body(q)
        for leg in range(len(LEGS)):
            jac = robot.foot_jacobian_body(q, leg)
            fd = np.empty((3, 3))
            for j in range(3):
                dq = np.zeros(N_JOINTS)
                dq[3 * leg + j] = h
                plus = robot.foot_positions_body(q + dq)[leg]
                minus = robot.foot_positions_body(q - dq)[leg]
                fd[:, j] = (plus - minus) / (2 * h)
            np.testing.assert_allclose(jac, fd, atol=1e-6)
            np.testing.assert_allclose(all_legs[leg], jac, atol=1e-12)


def test_inertia_is_symmetric_positive_definite(
    robot: RobotModel, configs: list[FloatArray]
) -> None:
    for q in configs:
        inertia = robot.inertia_body(q)
        np.testing.assert_allclose(inertia, inertia.T, atol=1e-12)
        eig = np.linalg.eigvalsh(inertia)
        assert eig.min() > 1e-3
        assert eig[0] + eig[1] >= eig[2]  # triangle inequality of a physical body


def test_prop_axes_are_unit_outward_knee_axes(
    robot: RobotModel, bullet: Bullet, configs: list[FloatArray]
) -> None:
    for q in configs:
        axes = robot.prop_axes_body(q)
        bullet.set_joints(q)
        for leg, name in enumerate(LEGS):
            assert np.linalg.norm(axes[leg]) == pytest.approx(1.0, abs=1e-12)
            assert np.sign(axes[leg][1]) == LEG_SIDE[leg]
            knee = bullet.joint[f"{name}_knee"]
            local_axis = np.array(
                p.getJointInfo(bullet.body, knee, physicsClientId=bullet.client)[13]
            )
            _, shank_rot = bullet.link_frame_in_base(f"{name}_shank")
            knee_axis = shank_rot @ local_axis
            outward = knee_axis * np.sign(knee_axis[1]) * LEG_SIDE[leg]
            np.testing.assert_allclose(axes[leg], outward, atol=1e-6)


def test_left_prop_thrust_rolls_left_side_up(robot: RobotModel, params: RobotParams) -> None:
    """At the stand pose the props sit below the CoM: thrust along e_i makes (r x f)_x > 0 for
    left props (positive roll, left side up) and < 0 for right props."""
    k = robot.kinematics(_stand(params))
    for leg in range(len(LEGS)):
        r = k.props_m[leg] - k.com_m
        torque = np.cross(r, 10.0 * k.prop_axes[leg])
        assert np.sign(torque[0]) == LEG_SIDE[leg]
        assert abs(torque[0]) > 0.5  # more than 5 cm of lever arm
        assert abs(torque[0]) > 5 * abs(torque[1])  # mainly roll


# ------------------------------------------------------------------------- stand pose and params


def test_stand_pose_is_within_limits_with_feet_under_hips(
    robot: RobotModel, params: RobotParams
) -> None:
    q = _stand(params)
    assert np.all(q >= robot.joint_lower_rad)
    assert np.all(q <= robot.joint_upper_rad)
    feet = robot.foot_positions_body(q)
    height = -feet[:, 2] + params.contact.foot_radius_m
    np.testing.assert_allclose(height, params.stand.base_height_m, atol=1e-4)
    np.testing.assert_allclose(feet[:, 0], robot.hip_positions_body[:, 0], atol=1e-3)
    com = robot.com_body(q)
    assert feet[:, 0].min() < com[0] < feet[:, 0].max()  # statically stable in pitch


def test_params_reject_inconsistent_thrust_coefficient() -> None:
    raw = msgspec.to_builtins(load_robot_params(PARAMS_PATH))
    raw["thruster"]["c_f_n_s2_per_rad2"] *= 1.1
    with pytest.raises(msgspec.ValidationError, match="c_f_n_s2_per_rad2"):
        msgspec.convert(raw, RobotParams)


def test_params_reject_wrong_stand_length() -> None:
    raw = msgspec.to_builtins(load_robot_params(PARAMS_PATH))
    raw["stand"]["joint_angles_rad"] = raw["stand"]["joint_angles_rad"][:11]
    with pytest.raises(msgspec.ValidationError, match="joint_angles_rad"):
        msgspec.convert(raw, RobotParams)


def test_wrong_joint_vector_shape_is_rejected(robot: RobotModel) -> None:
    with pytest.raises(ValueError, match="shape"):
        robot.kinematics(np.zeros(11))
    with pytest.raises(ValueError, match="leg"):
        robot.foot_jacobian_body(np.zeros(N_JOINTS), 4)
