"""Build the PyBullet world for one episode: ground plane, robot, masses, friction, motors.

Rebuilt from ``resetSimulation`` on every reset, so an episode never inherits solver or contact
caches from the previous one: a reset to seed s is bit-identical to a fresh process with seed s.

Choices a reviewer should know:

* PyBullet's default link damping (0.04 linear and angular, an artificial drag on every link)
  is set to 0: air drag is not part of the model, and it would break momentum balances.
* Friction: PyBullet multiplies the two bodies' coefficients; the ground has
  ``sim.ground_friction`` (1.0) and the feet the domain's ``friction``.
* Joint friction: each joint's default velocity motor is kept with target speed 0 and a force
  cap of ``servo.friction_nm``, which is PyBullet's implicit (stable at stick) Coulomb friction;
  the servo torque is then applied with TORQUE_CONTROL on top of it.
* ``servo.armature_kg_m2`` is NOT modelled: PyBullet has no rotor-inertia term.
* Inertias come from the URDF (``URDF_USE_INERTIA_FROM_FILE``), not from collision shapes.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pybullet as p

from shared.config.robot import RobotParams
from shared.config.sim import SimConfig
from shared.layout import FOOT_LINKS, JOINT_NAMES, PROP_LINKS


@dataclass(frozen=True)
class World:
    """Handles into one built world; indices follow ``shared.layout`` order."""

    client: int
    robot: int
    ground: int
    joint_ids: tuple[int, ...]  # PyBullet joint index of each layout joint
    foot_links: tuple[int, ...]
    prop_links: tuple[int, ...]
    total_mass_kg: float
    #: base link frame relative to the base inertial frame (PyBullet's "base" pose is the
    #: inertial one, whose axes are the principal axes, ~0.2 deg off the link frame here)
    base_link_in_inertial: tuple[tuple[float, ...], tuple[float, ...]]


def _index_by_name(client: int, robot: int) -> tuple[dict[str, int], dict[str, int]]:
    joints: dict[str, int] = {}
    links: dict[str, int] = {}
    for j in range(p.getNumJoints(robot, physicsClientId=client)):
        info = p.getJointInfo(robot, j, physicsClientId=client)
        joints[info[1].decode()] = j
        links[info[12].decode()] = j
    return joints, links


def build_world(
    client: int,
    urdf: Path,
    robot_params: RobotParams,
    sim: SimConfig,
    physics_hz: int,
    *,
    mass_scale: float,
    foot_friction: float,
    base_xyz_m: tuple[float, float, float],
) -> World:
    """Reset ``client`` and build the ground and the robot at ``base_xyz_m`` (joints at 0)."""
    cid = client
    p.resetSimulation(physicsClientId=cid)
    p.setPhysicsEngineParameter(
        fixedTimeStep=1.0 / physics_hz,
        numSubSteps=0,
        numSolverIterations=sim.solver_iterations,
        deterministicOverlappingPairs=1,
        physicsClientId=cid,
    )
    p.setGravity(0.0, 0.0, -sim.gravity_m_s2, physicsClientId=cid)
    plane = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=cid)
    ground = p.createMultiBody(0.0, plane, physicsClientId=cid)
    p.changeDynamics(ground, -1, lateralFriction=sim.ground_friction, physicsClientId=cid)
    robot = p.loadURDF(
        str(urdf), base_xyz_m, flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid
    )
    joints, links = _index_by_name(cid, robot)
    missing = [n for n in (*JOINT_NAMES, *FOOT_LINKS, *PROP_LINKS) if n not in joints | links]
    if missing:
        raise ValueError(f"{urdf}: missing joints or links {missing}")
    all_links = [-1, *range(p.getNumJoints(robot, physicsClientId=cid))]
    for link in all_links:
        info = p.getDynamicsInfo(robot, link, physicsClientId=cid)
        mass, inertia = info[0] * mass_scale, [i * mass_scale for i in info[2]]
        p.changeDynamics(robot, link, mass=mass, localInertiaDiagonal=inertia, physicsClientId=cid)
    # A SEPARATE call: PyBullet 3.2.7 writes a link's mass into the base when mass and damping
    # come in the same changeDynamics call (tests check the total mass after the build).
    p.changeDynamics(robot, -1, linearDamping=0.0, angularDamping=0.0, physicsClientId=cid)
    foot_links = tuple(links[n] for n in FOOT_LINKS)
    for link in foot_links:
        p.changeDynamics(robot, link, lateralFriction=foot_friction, physicsClientId=cid)
    joint_ids = tuple(joints[n] for n in JOINT_NAMES)
    friction = robot_params.servo.friction_nm
    p.setJointMotorControlArray(
        robot,
        list(joint_ids),
        p.VELOCITY_CONTROL,
        targetVelocities=[0.0] * len(joint_ids),
        forces=[friction] * len(joint_ids),
        physicsClientId=cid,
    )
    total = sum(p.getDynamicsInfo(robot, i, physicsClientId=cid)[0] for i in all_links)
    base_info = p.getDynamicsInfo(robot, -1, physicsClientId=cid)
    link_in_inertial = p.invertTransform(base_info[3], base_info[4])
    return World(
        client=cid,
        robot=robot,
        ground=ground,
        joint_ids=joint_ids,
        foot_links=foot_links,
        prop_links=tuple(links[n] for n in PROP_LINKS),
        total_mass_kg=total,
        base_link_in_inertial=(tuple(link_in_inertial[0]), tuple(link_in_inertial[1])),
    )
