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

from typing import NamedTuple

import numpy as np
import numpy.typing as npt
import pybullet as p

from services.sim.world import World

FloatArray = npt.NDArray[np.float64]


def rotation_matrix(quat_xyzw: tuple[float, ...]) -> FloatArray:
    """3x3 rotation (body -> world) of a quaternion (x, y, z, w)."""
    return np.array(p.getMatrixFromQuaternion(quat_xyzw), dtype=np.float64).reshape(3, 3)


class ContactReader:
    """Per-foot ground contact of one world: which feet touch, and the force on each.

    ``accumulate`` runs after every physics step and adds that step's per-foot force (the sum
    over its contact points) to running per-tick sums: PyBullet's tuples are read in Python,
    with no array per step.
    """

    def __init__(self, world: World) -> None:
        """Map the world's foot link indices to legs."""
        self._world = world
        self._leg_of_link = {link: leg for leg, link in enumerate(world.foot_links)}

    def accumulate(self, force_sum: list[float], touch: list[bool]) -> int:
        """Add this step's world force on each foot [N] to ``force_sum`` (12, leg-major) and
        set ``touch[leg]`` for each foot in contact; return the count of contact points on
        links that are not feet (shanks, base: a fall or a collision)."""
        w = self._world
        points = p.getContactPoints(bodyA=w.robot, bodyB=w.ground, physicsClientId=w.client)
        if not points:
            return 0
        acc: dict[int, list[float]] = {}
        other = 0
        for pt in points:
            leg = self._leg_of_link.get(pt[3])
            if leg is None:
                other += 1
                continue
            a = acc.get(leg)
            if a is None:
                a = acc[leg] = [0.0, 0.0, 0.0]
            fn, n, f1, d1, f2, d2 = pt[9], pt[7], pt[10], pt[11], pt[12], pt[13]
            for k in range(3):
                a[k] += fn * n[k] + f1 * d1[k] + f2 * d2[k]
        for leg, a in acc.items():
            touch[leg] = True
            i = 3 * leg
            force_sum[i] += a[0]
            force_sum[i + 1] += a[1]
            force_sum[i + 2] += a[2]
        return other


class BaseState(NamedTuple):
    """The base LINK frame's pose and velocity (Python floats, but ``rot``)."""

    pos: tuple[float, float, float]  # W
    quat: tuple[float, float, float, float]  # (x, y, z, w), B -> W
    rot: FloatArray  # 3x3, B -> W
    lin_vel: tuple[float, float, float]  # of the origin, W
    ang_vel_body: tuple[float, float, float]  # B


def base_state(world: World) -> BaseState:
    """Base LINK frame: position (W), quaternion (x, y, z, w), rotation matrix (B -> W),
    linear velocity of its origin (W) and angular velocity (B)."""
    cid, robot = world.client, world.robot
    com_pos, com_quat = p.getBasePositionAndOrientation(robot, physicsClientId=cid)
    lin, ang = p.getBaseVelocity(robot, physicsClientId=cid)
    rel_pos, rel_quat = world.base_link_in_inertial
    pos, quat = p.multiplyTransforms(com_pos, com_quat, rel_pos, rel_quat)
    rot = rotation_matrix(quat)
    wx, wy, wz = ang
    rx, ry, rz = (pos[0] - com_pos[0], pos[1] - com_pos[1], pos[2] - com_pos[2])
    vel = (  # v_origin = v_com + omega x (p_origin - p_com)
        lin[0] + wy * rz - wz * ry,
        lin[1] + wz * rx - wx * rz,
        lin[2] + wx * ry - wy * rx,
    )
    ox, oy, oz = (rot.T @ np.asarray(ang, dtype=np.float64)).tolist()
    return BaseState(pos, quat, rot, vel, (ox, oy, oz))


def joint_state(world: World) -> tuple[FloatArray, FloatArray]:
    """(12,) joint positions [rad] and velocities [rad/s], layout order."""
    states = p.getJointStates(world.robot, world.joint_ids, physicsClientId=world.client)
    q = np.fromiter((s[0] for s in states), dtype=np.float64, count=len(states))
    qd = np.fromiter((s[1] for s in states), dtype=np.float64, count=len(states))
    return q, qd


def y_axis(quat_xyzw: tuple[float, ...]) -> tuple[float, float, float]:
    """The local +y axis of a frame with orientation ``quat_xyzw``, in its parent's axes.

    The +y column of the rotation of (x, y, z, w) is (2(xy - wz), 1 - 2(x² + z²), 2(yz + wx)).
    """
    x, y, z, w = quat_xyzw
    return (2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x))
