"""The robot the dashboard draws: every visual where the kinematics put it, as viser primitives.

The scene tree ``RobotView`` builds (frames per joint, primitives under them) is composed here
into world poses and compared with Pinocchio's own placements of the visuals for random joint
angles, and the primitives' sizes and colours with the URDF's.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

from shared.layout import JOINT_NAMES
from web.robot_view import RobotView

URDF = Path(__file__).resolve().parents[3] / "configs" / "robot" / "husky_beta.urdf"


class Handle:
    def __init__(self, position: Any, wxyz: Any) -> None:
        self.position = tuple(position)
        self.wxyz = tuple(wxyz)


class RecordingScene:
    """Records every ``add_*`` call (method, keyword arguments) by scene path."""

    def __init__(self) -> None:
        self.calls: dict[str, tuple[str, dict[str, Any]]] = {}
        self.handles: dict[str, Handle] = {}

    def __getattr__(self, method: str) -> Any:
        def add(name: str, **kwargs: Any) -> Handle:
            self.calls[name] = (method, kwargs)
            h = Handle(kwargs.get("position", (0.0, 0.0, 0.0)), kwargs.get("wxyz", (1, 0, 0, 0)))
            self.handles[name] = h
            return h

        return add

    def world(self, path: str) -> pin.SE3:
        """The pose of ``path`` composed from the root down."""
        parts = path.strip("/").split("/")
        pose = pin.SE3.Identity()
        for i in range(len(parts)):
            h = self.handles.get("/" + "/".join(parts[: i + 1]))
            if h is None:
                continue
            w, x, y, z = h.wxyz
            rot = pin.Quaternion(w, x, y, z).toRotationMatrix()
            pose = pose * pin.SE3(rot, np.asarray(h.position, dtype=np.float64))
        return pose


@pytest.fixture(scope="module")
def reference() -> tuple[Any, Any]:
    model = pin.buildModelFromUrdf(str(URDF))
    return model, pin.buildGeomFromUrdf(model, str(URDF), pin.GeometryType.VISUAL)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_every_visual_is_where_the_kinematics_put_it(seed: int, reference: Any) -> None:
    model, visuals = reference
    scene = RecordingScene()
    view = RobotView(scene, URDF, JOINT_NAMES, "/world/robot")
    q = np.random.default_rng(seed).uniform(-1.2, 1.2, len(JOINT_NAMES))
    base_pos, base_quat = (0.3, -0.2, 0.4), (0.1, -0.2, 0.3, 0.927)  # x, y, z, w
    base_quat = tuple(np.asarray(base_quat) / np.linalg.norm(base_quat))
    view.set_pose(base_pos, base_quat, q.tolist())
    q_pin = pin.neutral(model)
    for name, angle in zip(JOINT_NAMES, q, strict=True):
        q_pin[model.joints[model.getJointId(name)].idx_q] = angle
    data, gdata = model.createData(), pin.GeometryData(visuals)
    pin.forwardKinematics(model, data, q_pin)
    pin.updateGeometryPlacements(model, data, visuals, gdata)
    x, y, z, w = base_quat
    base = pin.SE3(pin.Quaternion(w, x, y, z).toRotationMatrix(), np.asarray(base_pos))
    drawn = {p.rsplit("/", 1)[-1]: p for p, (m, _) in scene.calls.items() if m != "add_frame"}
    assert len(drawn) == visuals.ngeoms == 37
    for i, obj in enumerate(visuals.geometryObjects):
        want, got = base * gdata.oMg[i], scene.world(drawn[obj.name])
        assert np.allclose(got.translation, want.translation, atol=1e-9), obj.name
        assert np.allclose(got.rotation, want.rotation, atol=1e-9), obj.name


def test_primitives_keep_the_urdfs_sizes_and_colours() -> None:
    scene = RecordingScene()
    RobotView(scene, URDF, JOINT_NAMES, "/world/robot")
    kinds = [m for m, _ in scene.calls.values() if m != "add_frame"]
    assert (kinds.count("add_box"), kinds.count("add_cylinder"), kinds.count("add_icosphere")) == (
        17,
        16,
        4,
    )
    trunk = next(kw for p, (_, kw) in scene.calls.items() if p.endswith("/base_0"))
    assert np.allclose(trunk["dimensions"], (0.46, 0.12, 0.1)) and "opacity" not in trunk
    assert trunk["color"] == (56, 61, 69)  # the named material 0.22 0.24 0.27
    disc = next(kw for p, (_, kw) in scene.calls.items() if p.endswith("/FL_prop_1"))
    assert math.isclose(disc["radius"], 0.1905) and math.isclose(disc["height"], 0.004)
    assert math.isclose(disc["opacity"], 0.35, abs_tol=0.003) and disc["side"] == "double"


def test_a_joint_name_the_urdf_lacks_is_refused() -> None:
    with pytest.raises(ValueError, match="no revolute joints named"):
        RobotView(RecordingScene(), URDF, ("FL_knee", "tail"), "/world/robot")
