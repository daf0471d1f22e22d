"""The CRD network's per-leg input: a 24-d feature vector per leg, defined once, versioned.

Used by BOTH the dataset builder (``thrustwalk.learn.dataset``) and the inference service
(``services.crd.service``), so training and inference cannot drift apart. Any change to a slot,
its frame, unit or source bumps :data:`FEATURE_LAYOUT_VERSION`; a checkpoint records the
version it was trained with and the service refuses a mismatch.

Layout of one leg's vector: the paper's 21 slots ("leg's joint angles and velocities, foot and
propeller positions, the base's orientation, angular rates, linear velocity and thruster
actions") and, since layout 2, the leg's measured joint torques:

=====  ==================  ======================================================================
slot   name                meaning (frame, unit)
=====  ==================  ======================================================================
0-2    q_hf, q_hs, q_kn    this leg's joint angles, hip_frontal / hip_sagittal / knee [rad]
3-5    dq_hf, dq_hs, dq_kn this leg's joint velocities, same order [rad/s]
6-8    foot_x, _y, _z      foot-sphere centre, BODY frame, from the base link origin [m] (FK)
9-11   prop_x, _y, _z      rotor hub (thrust point), BODY frame, from the base origin [m] (FK)
12-13  roll, pitch         base orientation, Z-Y-X Euler angles of B in W [rad]
14-16  wx, wy, wz          base angular rate, BODY frame [rad/s]
17-19  vx, vy, vz          base linear velocity rotated into the BODY frame, R^T v_W [m/s]
20     thrust              this leg's applied propeller thrust (after the motor lag) [N]
21-23  tau_hf, _hs, _kn    this leg's measured joint torques, same joint order [N m]
=====  ==================  ======================================================================

3 + 3 + 3 + 3 + 2 + 3 + 3 + 1 + 3 = 24. Orientation is (roll, pitch) only: yaw is a free symmetry of
flat-ground contact dynamics (the features are otherwise body-frame), so including it would let
a net fit the heading of the training episodes instead of the physics. Positions come from
forward kinematics of the measured joint angles (:meth:`shared.robot.RobotModel.kinematics`),
which hardware can compute exactly like the simulator.

Why the torques (layout 2): the target is the BASE's angular acceleration, and the moments on
the base are the hip joints' reactions, which swinging and pushing legs change through their
joint accelerations; q and dq at one instant cannot tell those apart, the servo torques do (the
hardware has them from the servo current). Same data, split and seed, the 24-d net against the
paper's 21-d one: best validation loss 0.448 against 0.571, held-out E1 roll/pitch/yaw reduction
48 / 47 / 55 % against 45 / 40 / 46 % (models/README.md).

Mirror symmetry: the robot is symmetric about its body x-z plane and all joint axes are the same
on both sides (hip_frontal +x, hip_sagittal and knee +y). :data:`MIRROR_SIGNS` maps a right leg's
features into the frame of its left twin (y -> -y; axial quantities about x and z change sign);
:data:`FORCE_MIRROR_SIGNS` maps a force predicted in the mirrored frame back.
"""

from __future__ import annotations

from typing import Final

import numpy as np
import numpy.typing as npt

from shared.layout import JOINTS_PER_LEG, N_LEGS
from shared.messages import RobotState
from shared.robot import Kinematics
from shared.rotations import quat_to_matrix

FloatArray = npt.NDArray[np.float64]

FEATURE_LAYOUT_VERSION: Final = 2
N_FEATURES: Final = 24

#: Slot name -> (slice, frame and unit), in slot order. The single source of truth.
FEATURE_SLOTS: Final[dict[str, tuple[slice, str]]] = {
    "joint_pos": (slice(0, 3), "leg joints hip_frontal, hip_sagittal, knee [rad]"),
    "joint_vel": (slice(3, 6), "leg joints, same order [rad/s]"),
    "foot_pos": (slice(6, 9), "foot-sphere centre, body frame, from base origin [m]"),
    "prop_pos": (slice(9, 12), "rotor hub, body frame, from base origin [m]"),
    "roll_pitch": (slice(12, 14), "Z-Y-X Euler roll, pitch of B in W [rad]"),
    "ang_vel": (slice(14, 17), "base angular rate, body frame [rad/s]"),
    "lin_vel": (slice(17, 20), "base linear velocity, body frame [m/s]"),
    "thrust": (slice(20, 21), "this leg's applied thrust along its prop axis [N]"),
    "joint_torque": (slice(21, 24), "leg joints' measured torque, same order [N m]"),
}

_AXES = ("x", "y", "z")
FEATURE_NAMES: Final = (
    *(f"q_{j}" for j in JOINTS_PER_LEG),
    *(f"dq_{j}" for j in JOINTS_PER_LEG),
    *(f"foot_{a}" for a in _AXES),
    *(f"prop_{a}" for a in _AXES),
    "roll",
    "pitch",
    *(f"w{a}" for a in _AXES),
    *(f"v{a}" for a in _AXES),
    "thrust",
    *(f"tau_{j}" for j in JOINTS_PER_LEG),
)

#: Multiply a RIGHT leg's features by this to get its left-twin (mirrored) features.
MIRROR_SIGNS: Final = np.array(
    [-1, 1, 1] * 2 + [1, -1, 1] * 2 + [-1, 1] + [-1, 1, -1] + [1, -1, 1] + [1] + [-1, 1, 1],
    dtype=np.float64,
)
#: Multiply a force (polar vector) predicted in the mirrored frame by this to map it back.
FORCE_MIRROR_SIGNS: Final = np.array([1.0, -1.0, 1.0])

assert len(FEATURE_NAMES) == N_FEATURES == MIRROR_SIGNS.size
assert sum(s.stop - s.start for s, _ in FEATURE_SLOTS.values()) == N_FEATURES


def leg_features(state: RobotState, kin: Kinematics) -> FloatArray:
    """(4, 24) per-leg features of ``state`` (legs FL, FR, RL, RR; slots in the module table).

    ``kin`` must be ``model.kinematics(state.joint_pos_rad)``; it supplies the foot and prop
    positions so the features use the same FK on sim and hardware. Built as Python rows and
    one ``np.array``: the values are copied, only the body velocity ``R^T v`` is computed.
    """
    rot = quat_to_matrix(state.base_quat_xyzw)
    v_body = (rot.T @ np.asarray(state.base_lin_vel_m_s)).tolist()
    q, dq, tau, thrust = (
        state.joint_pos_rad,
        state.joint_vel_rad_s,
        state.joint_torque_nm,
        state.thrust_n,
    )
    base = [*state.base_rpy_rad[:2], *state.base_ang_vel_rad_s, *v_body]
    feet, props = kin.feet_m.tolist(), kin.props_m.tolist()
    rows = [
        [
            *q[j : j + 3],
            *dq[j : j + 3],
            *feet[leg],
            *props[leg],
            *base,
            thrust[leg],
            *tau[j : j + 3],
        ]
        for leg, j in enumerate(range(0, 3 * N_LEGS, 3))
    ]
    return np.array(rows, dtype=np.float64)


def unpack_leg_features(vec: FloatArray) -> dict[str, FloatArray]:
    """Split one leg's (24,) vector (or (..., 24) array) into named slots (see FEATURE_SLOTS)."""
    arr = np.asarray(vec)
    if arr.shape[-1] != N_FEATURES:
        raise ValueError(f"expected a last axis of {N_FEATURES}, got shape {arr.shape}")
    return {name: arr[..., sl] for name, (sl, _) in FEATURE_SLOTS.items()}


def contact_lever_arms(state: RobotState, kin: Kinematics, foot_radius_m: float) -> FloatArray:
    """(4, 3) d_i [m, BODY frame]: from the whole-body CoM to leg i's ground contact point.

    The contact point is the foot-sphere centre moved ``foot_radius_m`` down along WORLD z
    (flat ground), which is where a simulator's contact force acts: d_i = p_foot - c - r R^T e_z.
    """
    x, y, z, w = state.base_quat_xyzw
    n = x * x + y * y + z * z + w * w
    s = 2.0 / n if n > 0.0 else 0.0
    # R^T (0, 0, -1): minus row 2 of quat_to_matrix, from the same expressions
    down_body = np.array(
        [-(s * (x * z - y * w)), -(s * (y * z + x * w)), -(1 - s * (x * x + y * y))]
    )
    return np.asarray(kin.feet_m - kin.com_m + foot_radius_m * down_body)


def world_to_body(state: RobotState, vec3s_world: FloatArray) -> FloatArray:
    """Rotate (..., 3) world-frame vectors into ``state``'s body frame (R^T v)."""
    rot = quat_to_matrix(state.base_quat_xyzw)
    return np.asarray(np.asarray(vec3s_world) @ rot)
