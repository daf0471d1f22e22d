"""The robot's URDF in a viser scene, posed by base pose and 12 joint angles at low cost.

Why not ``viser.extras.ViserUrdf.update_cfg``: it recomputes yourdfpy's scene graph and converts
every joint's matrix with ``SO3.from_matrix``, about 9 ms per call here (18 % of a core at
20 Hz on a 2-core machine that also runs the controllers). Here each joint gets its own viser
frame whose rotation is the joint origin's quaternion times the axis-angle of q: twelve small
quaternion products. The URDF is read with Pinocchio, which the stack loads anyway (yourdfpy
with trimesh costs ~0.5 s of import at every dashboard start), and its visuals, primitives
(box, cylinder, sphere), become viser's primitives; a mesh visual is refused by name.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

Quat = tuple[float, float, float, float]  # w, x, y, z (viser's order)
_Q_EPS_RAD = 1e-4  # joint angle change below which a frame is not re-sent


def quat_mul(a: Quat, b: Quat) -> Quat:
    """Hamilton product a ⊗ b, both (w, x, y, z)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def axis_angle(axis: Sequence[float], angle_rad: float) -> Quat:
    """Rotation by ``angle_rad`` about the unit ``axis``, as (w, x, y, z)."""
    s = math.sin(angle_rad / 2.0)
    return (math.cos(angle_rad / 2.0), axis[0] * s, axis[1] * s, axis[2] * s)


def matrix_to_quat(rot: Any) -> Quat:
    """A rotation matrix as (w, x, y, z) (Shepperd's method, numerically safe)."""
    m = np.asarray(rot, dtype=np.float64)
    tr = float(m[0, 0] + m[1, 1] + m[2, 2])
    if tr > 0.0:
        s = math.sqrt(tr + 1.0) * 2.0
        q = (0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s)
    else:
        i = int(np.argmax(np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = math.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k]) * 2.0
        v = [0.0, 0.0, 0.0]
        v[i] = 0.25 * s
        v[j] = (m[j, i] + m[i, j]) / s
        v[k] = (m[k, i] + m[i, k]) / s
        q = ((m[k, j] - m[j, k]) / s, v[0], v[1], v[2])
    return (float(q[0]), float(q[1]), float(q[2]), float(q[3]))


def _shape(geometry: Any, where: str) -> tuple[str, dict[str, Any]]:
    """A URDF primitive (as Pinocchio's collision library holds it) as a viser ``add_*`` call."""
    kind = type(geometry).__name__
    if kind == "Box":
        return "add_box", {"dimensions": tuple(2.0 * np.asarray(geometry.halfSide))}
    if kind == "Cylinder":
        return "add_cylinder", {"radius": geometry.radius, "height": 2.0 * geometry.halfLength}
    if kind == "Sphere":
        return "add_icosphere", {"radius": geometry.radius}
    raise ValueError(f"{where}: visual geometry {kind} is not drawn (box, cylinder, sphere)")


def _add_visual(scene: Any, name: str, obj: Any) -> None:
    """One visual at its placement in its joint's frame, with its URDF colour; translucent
    materials (the propeller discs) stay translucent, drawn from both sides, casting no shadow."""
    add, size = _shape(obj.geometry, name)
    rgba = [round(255.0 * float(c)) for c in obj.meshColor]
    look: dict[str, Any] = {}
    if rgba[3] < 255:
        look = {"opacity": rgba[3] / 255.0, "side": "double", "cast_shadow": False}
    getattr(scene, add)(
        name,
        color=(rgba[0], rgba[1], rgba[2]),
        position=tuple(float(v) for v in obj.placement.translation),
        wxyz=matrix_to_quat(obj.placement.rotation),
        **size,
        **look,
    )


def _revolute_axis(model: Any, joint_id: int) -> tuple[float, float, float] | None:
    """The unit axis of a one-DoF revolute joint in its origin frame (its rotation after a unit
    velocity for one second, whatever Pinocchio's joint type); None for any other joint."""
    joint = model.joints[joint_id]
    if joint.nv != 1:
        return None
    data = model.createData()
    v = np.zeros(model.nv)
    v[joint.idx_v] = 1.0
    q = pin.integrate(model, pin.neutral(model), v)
    pin.forwardKinematics(model, data, q)
    rel = model.jointPlacements[joint_id].rotation.T @ data.liMi[joint_id].rotation
    axis = pin.log3(rel)
    if abs(float(np.linalg.norm(axis)) - 1.0) > 1e-6:  # prismatic: no rotation
        return None
    return (float(axis[0]), float(axis[1]), float(axis[2]))


@dataclass
class _Joint:
    frame: Any  # viser FrameHandle of the joint's child link
    origin: Quat
    axis: tuple[float, float, float]
    last_q: float = math.nan


class RobotView:
    """A URDF under ``root`` in a viser scene; ``set_pose`` moves the base and the joints.

    Pinocchio reads the URDF (fixed base: joint 0 is the base link, with the links fixed to it
    merged in, as each moving joint's links are) and its visual primitives with their
    placements in their joint's frame and their colours.
    """

    def __init__(self, scene: Any, urdf_path: Path, joint_names: Sequence[str], root: str) -> None:
        model = pin.buildModelFromUrdf(str(urdf_path))
        visuals = pin.buildGeomFromUrdf(model, str(urdf_path), pin.GeometryType.VISUAL)
        self.root = scene.add_frame(root, show_axes=False)
        paths = [root]
        joints: dict[str, _Joint] = {}
        for i in range(1, model.njoints):  # a parent always comes before its children
            name, origin = model.names[i], model.jointPlacements[i]
            paths.append(f"{paths[model.parents[i]]}/{name}")
            q0 = matrix_to_quat(origin.rotation)
            frame = scene.add_frame(
                paths[i], show_axes=False, position=tuple(origin.translation), wxyz=q0
            )
            axis = _revolute_axis(model, i)
            if axis is not None:
                joints[name] = _Joint(frame, q0, axis)
        missing = [n for n in joint_names if n not in joints]
        if missing:
            raise ValueError(f"{urdf_path}: no revolute joints named {missing}")
        self._joints = [joints[n] for n in joint_names]
        for obj in visuals.geometryObjects:
            _add_visual(scene, f"{paths[obj.parentJoint]}/{obj.name}", obj)

    def set_pose(
        self, base_pos_m: Sequence[float], base_quat_xyzw: Sequence[float], q: Sequence[float]
    ) -> None:
        """Place the base (world frame, quaternion x, y, z, w) and set the joint angles."""
        x, y, z, w = base_quat_xyzw
        self.root.position = (base_pos_m[0], base_pos_m[1], base_pos_m[2])
        self.root.wxyz = (w, x, y, z)
        for joint, angle in zip(self._joints, q, strict=True):
            if abs(angle - joint.last_q) > _Q_EPS_RAD or math.isnan(joint.last_q):
                joint.frame.wxyz = quat_mul(joint.origin, axis_angle(joint.axis, angle))
                joint.last_q = angle
