"""The robot's URDF in a viser scene, posed by base pose and 12 joint angles at low cost.

Why not ``viser.extras.ViserUrdf.update_cfg``: it recomputes yourdfpy's scene graph and converts
every joint's matrix with ``SO3.from_matrix``, about 9 ms per call here (18 % of a core at
20 Hz on a 2-core machine that also runs the controllers). The geometry is loaded the same way
(yourdfpy + trimesh, one mesh per visual), but each joint gets its own viser frame whose rotation
is the joint origin's quaternion times the axis-angle of q: twelve small quaternion products.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yourdfpy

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


def _add_mesh(scene: Any, name: str, mesh: Any) -> None:
    """A mesh with its URDF colour; translucent materials (the propeller discs) stay translucent
    (``add_mesh_trimesh`` drops the alpha)."""
    rgba = getattr(mesh.visual, "main_color", None)
    if rgba is not None and int(rgba[3]) < 255:
        color = (int(rgba[0]), int(rgba[1]), int(rgba[2]))
        scene.add_mesh_simple(
            name,
            mesh.vertices,
            mesh.faces,
            color=color,
            opacity=int(rgba[3]) / 255.0,
            side="double",
            cast_shadow=False,
        )
    else:
        scene.add_mesh_trimesh(name, mesh)


@dataclass
class _Joint:
    frame: Any  # viser FrameHandle of the child link
    origin: Quat
    axis: tuple[float, float, float]
    last_q: float = math.nan


class RobotView:
    """A URDF under ``root`` in a viser scene; ``set_pose`` moves the base and the joints."""

    def __init__(self, scene: Any, urdf_path: Path, joint_names: Sequence[str], root: str) -> None:
        urdf = yourdfpy.URDF.load(str(urdf_path))
        self.root = scene.add_frame(root, show_axes=False)
        paths: dict[str, str] = {urdf.base_link: root}
        joints: dict[str, _Joint] = {}
        pending = list(urdf.robot.joints)
        while pending:  # URDF joint order need not be parent-first
            ready = [j for j in pending if j.parent in paths]
            if not ready:
                raise ValueError(f"{urdf_path}: joints not connected to the base: {pending}")
            for j in ready:
                pending.remove(j)
                paths[j.child] = f"{paths[j.parent]}/{j.child}"
                origin = np.eye(4) if j.origin is None else np.asarray(j.origin)
                q0 = matrix_to_quat(origin[:3, :3])
                frame = scene.add_frame(
                    paths[j.child], show_axes=False, position=tuple(origin[:3, 3]), wxyz=q0
                )
                if j.type in ("revolute", "continuous"):
                    ax = np.asarray(j.axis, dtype=np.float64)
                    ax /= np.linalg.norm(ax)
                    joints[j.name] = _Joint(frame, q0, (float(ax[0]), float(ax[1]), float(ax[2])))
        missing = [n for n in joint_names if n not in joints]
        if missing:
            raise ValueError(f"{urdf_path}: no revolute joints named {missing}")
        self._joints = [joints[n] for n in joint_names]
        graph = urdf.scene.graph
        for name, mesh in urdf.scene.geometry.items():
            link = graph.transforms.parents[name]
            placed = mesh.copy()
            placed.apply_transform(graph.get(frame_to=name, frame_from=link)[0])
            _add_mesh(scene, f"{paths[link]}/{name}", placed)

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
