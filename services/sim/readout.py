"""Read the robot's state and ground truth out of PyBullet, in the frames of shared.messages.

* Base pose: the base LINK frame. PyBullet reports the base's inertial frame (principal
  axes), so it is composed with the link-in-inertial transform; velocities are transferred to
  the link origin.
* Angular velocity in the BODY frame: ``R^T omega_world``.
* Euler angles intrinsic Z-Y-X (roll, pitch, yaw), from the quaternion (x, y, z, w).
* Contact forces: per contact point the force ON THE ROBOT is
  ``normal * n + friction1 * d1 + friction2 * d2`` with ``n`` PyBullet's contactNormalOnB
  (from the ground towards the robot) and ``d1, d2`` its lateral friction directions. A test
  checks the sign convention against a sustained sideways push.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pybullet as p

from services.sim.world import World
from shared.layout import N_LEGS

FloatArray = npt.NDArray[np.float64]


def rotation_matrix(quat_xyzw: tuple[float, ...]) -> FloatArray:
    """3x3 rotation (body -> world) of a quaternion (x, y, z, w)."""
    return np.array(p.getMatrixFromQuaternion(quat_xyzw), dtype=np.float64).reshape(3, 3)


class ContactReader:
    """Per-foot ground contact of one world: which feet touch, and the force on each."""

    def __init__(self, world: World) -> None:
        """Map the world's foot link indices to legs."""
        self._world = world
        self._leg_of_link = {link: leg for leg, link in enumerate(world.foot_links)}

    def read(self) -> tuple[FloatArray, npt.NDArray[np.bool_], int]:
        """(4, 3) world force on each foot [N], (4,) contact flags, and the count of contact
        points on links that are not feet (shanks, base: a fall or a collision)."""
        w = self._world
        acc = [[0.0, 0.0, 0.0] for _ in range(N_LEGS)]
        touch = np.zeros(N_LEGS, dtype=bool)
        other = 0
        points = p.getContactPoints(bodyA=w.robot, bodyB=w.ground, physicsClientId=w.client)
        for pt in points:
            leg = self._leg_of_link.get(pt[3])
            if leg is None:
                other += 1
                continue
            touch[leg] = True
            fn, n, f1, d1, f2, d2 = pt[9], pt[7], pt[10], pt[11], pt[12], pt[13]
            a = acc[leg]
            for k in range(3):
                a[k] += fn * n[k] + f1 * d1[k] + f2 * d2[k]
        return np.array(acc, dtype=np.float64), touch, other


def base_state(
    world: World,
) -> tuple[FloatArray, tuple[float, ...], FloatArray, FloatArray, FloatArray]:
    """Base LINK frame: position (W), quaternion (x, y, z, w), rotation matrix (B -> W),
    linear velocity of its origin (W) and angular velocity (B)."""
    cid, robot = world.client, world.robot
    com_pos, com_quat = p.getBasePositionAndOrientation(robot, physicsClientId=cid)
    lin, ang = p.getBaseVelocity(robot, physicsClientId=cid)
    rel_pos, rel_quat = world.base_link_in_inertial
    pos_t, quat_t = p.multiplyTransforms(com_pos, com_quat, rel_pos, rel_quat)
    pos = np.asarray(pos_t, dtype=np.float64)
    rot = rotation_matrix(quat_t)
    omega_w = np.asarray(ang, dtype=np.float64)
    wx, wy, wz = ang
    rx, ry, rz = (pos_t[0] - com_pos[0], pos_t[1] - com_pos[1], pos_t[2] - com_pos[2])
    vel = np.array(  # v_origin = v_com + omega x (p_origin - p_com)
        (lin[0] + wy * rz - wz * ry, lin[1] + wz * rx - wx * rz, lin[2] + wx * ry - wy * rx)
    )
    return pos, tuple(quat_t), rot, vel, rot.T @ omega_w


def joint_state(world: World) -> tuple[FloatArray, FloatArray]:
    """(12,) joint positions [rad] and velocities [rad/s], layout order."""
    states = p.getJointStates(world.robot, world.joint_ids, physicsClientId=world.client)
    q = np.fromiter((s[0] for s in states), dtype=np.float64, count=len(states))
    qd = np.fromiter((s[1] for s in states), dtype=np.float64, count=len(states))
    return q, qd


def link_positions(world: World, links: tuple[int, ...]) -> FloatArray:
    """(n, 3) world positions of the link FRAMES (not their CoMs)."""
    states = p.getLinkStates(
        world.robot, list(links), computeForwardKinematics=1, physicsClientId=world.client
    )
    return np.array([s[4] for s in states], dtype=np.float64)


def link_y_axes(world: World, links: tuple[int, ...]) -> tuple[FloatArray, FloatArray]:
    """(n, 3) world positions of the link frames and (n, 3) their local +y axes in W.

    The +y column of the rotation of (x, y, z, w) is (2(xy - wz), 1 - 2(x² + z²), 2(yz + wx)),
    written out because this runs every physics step while a prop turns.
    """
    states = p.getLinkStates(
        world.robot, list(links), computeForwardKinematics=1, physicsClientId=world.client
    )
    pos = np.array([s[4] for s in states], dtype=np.float64)
    axes = np.array(
        [
            (2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x))
            for x, y, z, w in (s[5] for s in states)
        ],
        dtype=np.float64,
    )
    return pos, axes
