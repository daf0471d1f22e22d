"""Every message type round-trips through JSON, has a JSON schema, and rejects bad payloads."""

from __future__ import annotations

import math
import typing

import msgspec
import pytest

from shared.messages import (
    ALL_MESSAGES,
    JointCommand,
    Msg,
    Push,
    RobotState,
    ThrustCommand,
    check_finite,
)
from shared.topics import ALL_TOPICS, topic_for_key
from tests.samples import samples


def test_every_message_type_has_a_sample() -> None:
    assert set(samples()) == set(ALL_MESSAGES)


@pytest.mark.parametrize("msg_type", ALL_MESSAGES, ids=lambda t: t.__name__)
def test_round_trip_and_schema(msg_type: type[Msg]) -> None:
    msg = samples()[msg_type]
    assert msgspec.json.decode(msgspec.json.encode(msg), type=msg_type) == msg
    schema = msgspec.json.schema(msg_type)
    assert schema["$ref"].endswith(msg_type.__name__)
    typing.get_type_hints(msg_type)  # every annotation resolves


def test_every_topic_carries_a_known_message() -> None:
    for topic in ALL_TOPICS:
        assert topic.msg_type in ALL_MESSAGES
        assert topic_for_key(topic.key("husky", service="sim")) is topic


@pytest.mark.parametrize(
    ("payload", "msg_type"),
    [
        (b'{"tick": 1, "joint_pos_rad": [0.0, 0.0]}', JointCommand),  # wrong length
        (b'{"tick": -1, "joint_pos_rad": [0.0,0,0,0,0,0,0,0,0,0,0,0]}', JointCommand),  # range
        (
            b'{"tick": 1, "thrust_n": [1e999, 0, 0, 0], "prop_speed_rad_s": [0,0,0,0]}',
            ThrustCommand,
        ),
        (b'{"tick": 1, "thrust_n": [-1, 0, 0, 0], "prop_speed_rad_s": [0,0,0,0]}', ThrustCommand),
        (b'{"force_world_n": [null, 0, 0], "duration_s": 0.5}', Push),  # NaN encodes as null
        (b"not json", RobotState),
    ],
)
def test_bad_payloads_fail_to_decode(payload: bytes, msg_type: type[Msg]) -> None:
    with pytest.raises((msgspec.DecodeError, msgspec.ValidationError)):
        msgspec.json.decode(payload, type=msg_type)


def test_a_nonfinite_message_is_built_but_never_decoded() -> None:
    push = Push(force_world_n=(float("nan"), 0.0, 0.0), duration_s=0.5)  # no check on the hot path
    with pytest.raises(ValueError, match="finite"):
        check_finite(push)
    with pytest.raises(msgspec.ValidationError, match="null"):  # NaN and Inf encode as null
        msgspec.json.decode(msgspec.json.encode(push), type=Push)
    state = samples()[RobotState]
    inf = msgspec.structs.replace(state, thrust_n=(math.inf, 0.0, 0.0, 0.0))
    with pytest.raises(msgspec.ValidationError):
        msgspec.json.decode(msgspec.json.encode(inf), type=RobotState)


def test_check_finite_passes_large_finite_vectors() -> None:
    check_finite(samples()[RobotState])
    check_finite(JointCommand(tick=0, joint_pos_rad=(1e308,) * 12))  # no overflowing sum
