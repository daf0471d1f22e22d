"""shared.foxglove: FrameTransforms valid against Foxglove's published schema, true to the URDF."""

from __future__ import annotations

import copy
import hashlib
import json
from pathlib import Path
from typing import Any

import jsonschema
import msgspec
import numpy as np
import pytest

from shared.config import load_stack
from shared.foxglove import (
    SCHEMA_NAME,
    WORLD_FRAME,
    FrameTransforms,
    is_tf_key,
    schema_data,
    tf_key,
    urdf_joints,
)
from shared.layout import BASE_LINK, FOOT_LINKS, JOINT_NAMES, PROP_LINKS
from shared.messages import RobotState
from shared.robot import PROP_AXIS_LOCAL, RobotModel, load_robot
from tests.foxglove_frames import in_base
from tests.samples import samples

#: sha256 of the vendored schema: Foxglove's ``FrameTransforms`` of @foxglove/schemas 2.1.0
#: (shared/schemas/README.md says how it was extracted).
SCHEMA_SHA256 = "95a598789fd7e5a588448cd527fce6a90830a64613ed0daa514a954f7c597099"
STAMP_NS = 1_798_000_000_123_456_789


@pytest.fixture(scope="module")
def model() -> RobotModel:
    return load_robot(load_stack([]))[0]


@pytest.fixture(scope="module")
def frames(model: RobotModel) -> FrameTransforms:
    return FrameTransforms(model.urdf_path)


def _strict(schema: Any) -> Any:
    """The schema with ``additionalProperties: false`` on every object: no field Foxglove ignores."""
    out = copy.deepcopy(schema)

    def walk(node: Any) -> None:
        if isinstance(node, dict):
            if node.get("type") == "object" and "properties" in node:
                node["additionalProperties"] = False
            for value in node.values():
                walk(value)
        elif isinstance(node, list):
            for value in node:
                walk(value)

    walk(out)
    return out


def _states(model: RobotModel, n: int, seed: int = 0) -> list[RobotState]:
    """``n`` states with random joint angles within the limits and random base poses."""
    rng = np.random.default_rng(seed)
    base = samples()[RobotState]
    assert isinstance(base, RobotState)
    out = []
    for _ in range(n):
        q = rng.uniform(model.joint_lower_rad, model.joint_upper_rad)
        quat = rng.normal(size=4)
        quat /= np.linalg.norm(quat)
        out.append(
            msgspec.structs.replace(
                base,
                joint_pos_rad=tuple(float(v) for v in q),
                base_pos_m=tuple(float(v) for v in rng.uniform(-2.0, 2.0, 3)),
                base_quat_xyzw=tuple(float(v) for v in quat),
            )
        )
    return out


def test_the_schema_is_foxgloves_published_file() -> None:
    data = schema_data()
    assert hashlib.sha256(data).hexdigest() == SCHEMA_SHA256
    schema = json.loads(data)
    assert schema["title"] == SCHEMA_NAME
    jsonschema.Draft202012Validator.check_schema(schema)


def test_messages_validate_against_the_published_schema(
    frames: FrameTransforms, model: RobotModel
) -> None:
    schema = json.loads(schema_data())
    published = jsonschema.Draft202012Validator(schema)
    strict = jsonschema.Draft202012Validator(_strict(schema))
    for state in [samples()[RobotState], *_states(model, 20)]:
        assert isinstance(state, RobotState)
        message = json.loads(frames.encode(state, STAMP_NS))
        published.validate(message)
        strict.validate(message)


def test_one_transform_per_link_with_the_urdf_parents(
    frames: FrameTransforms, model: RobotModel
) -> None:
    state = samples()[RobotState]
    assert isinstance(state, RobotState)
    message = frames.message(state, STAMP_NS)
    edges = [(t["parent_frame_id"], t["child_frame_id"]) for t in message["transforms"]]
    joints = urdf_joints(model.urdf_path)
    assert edges[0] == (WORLD_FRAME, BASE_LINK)
    assert sorted(edges[1:]) == sorted((j.parent, j.child) for j in joints)
    children = [child for _, child in edges]
    assert len(children) == len(set(children))  # every frame has one parent
    assert set(frames.frames) == {WORLD_FRAME, *children}
    assert {t["timestamp"]["sec"] for t in message["transforms"]} == {STAMP_NS // 10**9}
    assert {t["timestamp"]["nsec"] for t in message["transforms"]} == {STAMP_NS % 10**9}


def test_world_to_base_is_the_base_pose(frames: FrameTransforms, model: RobotModel) -> None:
    for state in _states(model, 5, seed=1):
        first = frames.message(state, STAMP_NS)["transforms"][0]
        t, r = first["translation"], first["rotation"]
        assert (t["x"], t["y"], t["z"]) == state.base_pos_m
        assert (r["x"], r["y"], r["z"], r["w"]) == state.base_quat_xyzw


def test_chained_frames_give_pinocchios_feet_and_props(
    frames: FrameTransforms, model: RobotModel
) -> None:
    for state in _states(model, 50, seed=2):
        q = np.asarray(state.joint_pos_rad)
        message = frames.message(state, STAMP_NS)
        feet = np.array([in_base(message, f)[:3, 3] for f in FOOT_LINKS])
        props = [in_base(message, p) for p in PROP_LINKS]
        np.testing.assert_allclose(feet, model.foot_positions_body(q), rtol=0, atol=1e-12)
        np.testing.assert_allclose(
            np.array([p[:3, 3] for p in props]), model.prop_positions_body(q), rtol=0, atol=1e-12
        )
        np.testing.assert_allclose(
            np.array([p[:3, PROP_AXIS_LOCAL] for p in props]),
            model.prop_axes_body(q),
            rtol=0,
            atol=1e-12,
        )


def test_keys() -> None:
    assert tf_key("husky") == "thrustwalk/husky/tf"
    assert is_tf_key("thrustwalk/husky/tf")
    assert not is_tf_key("thrustwalk/husky/state")
    assert not is_tf_key("other/husky/tf")


def test_a_urdf_without_the_layouts_joints_is_refused(tmp_path: Path, model: RobotModel) -> None:
    text = model.urdf_path.read_text()
    renamed = tmp_path / "renamed.urdf"
    renamed.write_text(text.replace(f'name="{JOINT_NAMES[0]}"', 'name="FL_other"'))
    with pytest.raises(ValueError, match="movable joints"):
        FrameTransforms(renamed)


def test_the_schema_check_has_teeth(frames: FrameTransforms) -> None:
    schema = json.loads(schema_data())
    state = samples()[RobotState]
    assert isinstance(state, RobotState)
    message = frames.message(state, STAMP_NS)
    missing = copy.deepcopy(message)
    del missing["transforms"][3]["rotation"]["w"]
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(missing, schema, cls=jsonschema.Draft202012Validator)
    extra = copy.deepcopy(message)
    extra["transforms"][0]["frame"] = "world"
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(extra, _strict(schema), cls=jsonschema.Draft202012Validator)
    negative = copy.deepcopy(message)
    negative["transforms"][0]["timestamp"]["nsec"] = 10**9
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(negative, schema, cls=jsonschema.Draft202012Validator)
