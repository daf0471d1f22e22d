"""The robot's frames for Foxglove: a ``foxglove.FrameTransforms`` message (JSON) per RobotState.

Foxglove's 3D panel places the links of a URDF by the transforms it has received, frame id =
link name. One message carries the whole tree of one state:

* ``world`` -> ``base``: the base pose (``base_pos_m``, ``base_quat_xyzw``);
* parent link -> child link for EVERY joint of the URDF, as the URDF defines it
  (``x_parent = T_origin · Rot(axis, q) · x_child``): the fixed joints at their origin, the 12
  revolute joints of :data:`shared.layout.JOINT_NAMES` at the state's ``joint_pos_rad``.

Sending the fixed joints too leaves nothing to the viewer's own URDF handling, and every edge
keeps the parent the URDF gives it. The timestamp is the time the message is stamped with
(the recorder passes the state's log time, the clock Foxglove plays a recording on).

The JSON schema is Foxglove's own, vendored from ``@foxglove/schemas`` (``shared/schemas``);
the recorder registers it verbatim under the well-known name ``foxglove.FrameTransforms``.
Pure: no bus, no files written; the URDF is read once, with the standard library.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import msgspec

from shared.layout import BASE_LINK, JOINT_NAMES
from shared.messages import RobotState
from shared.rotations import rpy_to_quat_xyzw
from shared.topics import ROOT

SCHEMA_NAME = "foxglove.FrameTransforms"
SCHEMA_ENCODING = "jsonschema"
SCHEMA_PATH = Path(__file__).parent / "schemas" / "foxglove.FrameTransforms.json"
WORLD_FRAME = "world"
_MOVABLE = ("revolute", "continuous")
_NS = 1_000_000_000

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]  # x, y, z, w


def tf_key(robot: str) -> str:
    """The recording channel of ``robot``'s frames: ``thrustwalk/<robot>/tf``."""
    return f"{ROOT}/{robot}/tf"


def is_tf_key(key: str) -> bool:
    """Whether ``key`` is some robot's frames channel (``thrustwalk/<robot>/tf``)."""
    parts = key.split("/")
    return len(parts) == 3 and parts[0] == ROOT and parts[2] == "tf"


def schema_data() -> bytes:
    """Foxglove's published JSON schema of ``foxglove.FrameTransforms`` (the vendored file)."""
    return SCHEMA_PATH.read_bytes()


@dataclass(frozen=True)
class UrdfJoint:
    """One ``<joint>`` of a URDF: its kind, links, origin and (unit) axis."""

    name: str
    kind: str
    parent: str
    child: str
    origin_xyz: Vec3
    origin_quat: Quat  # of the origin's rpy (fixed-axis roll, pitch, yaw = Rz Ry Rx)
    axis: Vec3


def _vec3(element: ET.Element | None, attr: str, default: Vec3) -> Vec3:
    text = element.get(attr) if element is not None else None
    if text is None:
        return default
    x, y, z = (float(v) for v in text.split())
    return (x, y, z)


def urdf_joints(path: Path) -> tuple[UrdfJoint, ...]:
    """Every joint of the URDF at ``path``, in file order."""
    out = []
    for j in ET.parse(path).getroot().iter("joint"):
        origin = j.find("origin")
        parent, child = j.find("parent"), j.find("child")
        if parent is None or child is None:
            raise ValueError(f"{path}: joint {j.get('name')!r} lacks its parent or child link")
        ax, ay, az = _vec3(j.find("axis"), "xyz", (1.0, 0.0, 0.0))
        norm = math.sqrt(ax * ax + ay * ay + az * az)
        qx, qy, qz, qw = (float(v) for v in rpy_to_quat_xyzw(_vec3(origin, "rpy", (0.0,) * 3)))
        out.append(
            UrdfJoint(
                name=j.get("name", ""),
                kind=j.get("type", ""),
                parent=parent.get("link", ""),
                child=child.get("link", ""),
                origin_xyz=_vec3(origin, "xyz", (0.0, 0.0, 0.0)),
                origin_quat=(qx, qy, qz, qw),
                axis=(ax / norm, ay / norm, az / norm),
            )
        )
    return tuple(out)


def quat_mul(a: Quat, b: Quat) -> Quat:
    """Hamilton product ``a ⊗ b`` of quaternions ordered (x, y, z, w): rotate by b, then a."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    )


def _vector(v: Vec3) -> dict[str, float]:
    return {"x": v[0], "y": v[1], "z": v[2]}


def _quaternion(q: Quat) -> dict[str, float]:
    return {"x": q[0], "y": q[1], "z": q[2], "w": q[3]}


class FrameTransforms:
    """Builds the ``foxglove.FrameTransforms`` message of a state for one URDF.

    The URDF's root link must be ``base`` and its movable joints exactly the revolute joints of
    :data:`shared.layout.JOINT_NAMES` (what every RobotState carries).
    """

    def __init__(self, urdf_path: Path, *, world_frame: str = WORLD_FRAME) -> None:
        joints = urdf_joints(urdf_path)
        self.world_frame = world_frame
        children = {j.child for j in joints}
        roots = {j.parent for j in joints} - children
        if roots != {BASE_LINK}:
            raise ValueError(f"{urdf_path}: root link(s) {sorted(roots)}, expected {BASE_LINK!r}")
        other = [j.name for j in joints if j.kind not in (*_MOVABLE, "fixed")]
        if other:
            raise ValueError(f"{urdf_path}: joints of unsupported kinds: {other}")
        movable = {j.name: j for j in joints if j.kind in _MOVABLE}
        if set(movable) != set(JOINT_NAMES):
            raise ValueError(
                f"{urdf_path}: movable joints {sorted(movable)} are not {sorted(JOINT_NAMES)}"
            )
        self._movable = [(JOINT_NAMES.index(name), j) for name, j in movable.items()]
        self._fixed = [
            (j.parent, j.child, _vector(j.origin_xyz), _quaternion(j.origin_quat))
            for j in joints
            if j.kind == "fixed"
        ]
        self.frames = (world_frame, BASE_LINK, *(j.child for j in joints))

    def message(self, state: RobotState, stamp_ns: int) -> dict[str, Any]:
        """The message for ``state``, every transform stamped ``stamp_ns`` (ns, >= 0)."""
        stamp = {"sec": stamp_ns // _NS, "nsec": stamp_ns % _NS}

        def transform(
            parent: str, child: str, translation: dict[str, float], rotation: dict[str, float]
        ) -> dict[str, Any]:
            return {
                "timestamp": stamp,
                "parent_frame_id": parent,
                "child_frame_id": child,
                "translation": translation,
                "rotation": rotation,
            }

        qx, qy, qz, qw = state.base_quat_xyzw
        out = [
            transform(
                self.world_frame,
                BASE_LINK,
                _vector(state.base_pos_m),
                _quaternion((qx, qy, qz, qw)),
            )
        ]
        q = state.joint_pos_rad
        for index, j in self._movable:
            half = 0.5 * q[index]
            s = math.sin(half)
            about_axis = (j.axis[0] * s, j.axis[1] * s, j.axis[2] * s, math.cos(half))
            rotation = quat_mul(j.origin_quat, about_axis)
            out.append(transform(j.parent, j.child, _vector(j.origin_xyz), _quaternion(rotation)))
        out.extend(transform(*fixed) for fixed in self._fixed)
        return {"transforms": out}

    def encode(self, state: RobotState, stamp_ns: int) -> bytes:
        """:meth:`message` as JSON."""
        return msgspec.json.encode(self.message(state, stamp_ns))
