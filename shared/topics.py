"""The key-expression table: every topic, paired with its message type (DESIGN.md).

A ``Topic`` is a key template with ``{robot}`` (and for health ``{service}``) placeholders;
``Topic.key(robot)`` gives the concrete key. Services never spell a key by hand.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Generic, TypeVar

from shared.messages import (
    ArmReply,
    ArmRequest,
    CrdPrediction,
    EStop,
    GaitCommand,
    GaitPhase,
    Health,
    JointCommand,
    ModeCommand,
    MpcDiagnostics,
    Msg,
    Push,
    PushAck,
    ResetReply,
    ResetRequest,
    RobotState,
    ThrustCommand,
)

M = TypeVar("M", bound=Msg)
ROOT = "thrustwalk"


@dataclass(frozen=True)
class Topic(Generic[M]):
    """A key template and the message type carried on it."""

    template: str
    msg_type: type[M]
    reliable: bool = True  # reliable topics publish with CongestionControl.BLOCK

    def key(self, robot: str, **fields: str) -> str:
        """The concrete key expression for ``robot`` (and e.g. ``service=`` for health)."""
        return self.template.format(robot=robot, **fields)

    @property
    def name(self) -> str:
        """Short name: the template without the ``thrustwalk/{robot}/`` prefix."""
        return self.template.removeprefix(f"{ROOT}/{{robot}}/")


R = TypeVar("R", bound=Msg)


@dataclass(frozen=True)
class Service(Generic[M, R]):
    """A queryable key: the request type it takes and the reply type it answers with."""

    template: str
    request_type: type[M]
    reply_type: type[R]

    def key(self, robot: str) -> str:
        """The concrete key expression for ``robot``."""
        return self.template.format(robot=robot)


_P = f"{ROOT}/{{robot}}"

STATE = Topic(f"{_P}/state", RobotState)
#: The same RobotState on the MPC's ticks only (``tick % rates.control_per_mpc == 0``, including
#: lockstep resends), for the services that use no other: crd, mpc, the dashboard. The plant
#: publishes both through ``Bus.state_publisher``; every-tick consumers (gait, recorder) keep
#: ``STATE``.
STATE_MPC = Topic(f"{_P}/state/mpc_rate", RobotState)
CMD_JOINTS = Topic(f"{_P}/cmd/joints", JointCommand)
CMD_THRUST = Topic(f"{_P}/cmd/thrust", ThrustCommand)
CRD_PREDICTION = Topic(f"{_P}/crd/prediction", CrdPrediction)
MPC_DIAGNOSTICS = Topic(f"{_P}/mpc/diagnostics", MpcDiagnostics)
GAIT_PHASE = Topic(f"{_P}/gait/phase", GaitPhase)
PUSH = Topic(f"{_P}/disturbance/push", Push)
CONTROL_MODE = Topic(f"{_P}/control/mode", ModeCommand)
CONTROL_GAIT = Topic(f"{_P}/control/gait", GaitCommand)
#: The e-stop's engagement (every role of the stack may send it) and its release (operators and
#: the dashboard only), apart so that access control tells them by key; a message whose
#: ``engaged`` contradicts its key is dropped (``Bus.subscribe_estop``, ``estop_topic``).
CONTROL_ESTOP = Topic(f"{_P}/control/estop", EStop)
CONTROL_ESTOP_RELEASE = Topic(f"{_P}/control/estop/release", EStop)
HEALTH = Topic(f"{_P}/health/{{service}}", Health, reliable=False)

#: Push with an answer: the plant replies accepted or refused (``thrustwalk push`` uses it).
PUSH_REQUEST = Service(f"{_P}/disturbance/push_request", Push, PushAck)
RESET = Service(f"{_P}/control/reset", ResetRequest, ResetReply)
ARM = Service(f"{_P}/control/arm", ArmRequest, ArmReply)

#: Every published topic (health is a family: one key per service).
ALL_TOPICS: tuple[Topic[Msg], ...] = (
    STATE,
    STATE_MPC,
    CMD_JOINTS,
    CMD_THRUST,
    CRD_PREDICTION,
    MPC_DIAGNOSTICS,
    GAIT_PHASE,
    PUSH,
    CONTROL_MODE,
    CONTROL_GAIT,
    CONTROL_ESTOP,
    CONTROL_ESTOP_RELEASE,
    HEALTH,
)  # type: ignore[assignment]


def estop_topic(engaged: bool) -> Topic[EStop]:
    """The key an e-stop message with ``engaged`` goes on."""
    return CONTROL_ESTOP if engaged else CONTROL_ESTOP_RELEASE


def liveliness_key(robot: str, service: str) -> str:
    """The liveliness token a running service holds."""
    return f"{ROOT}/{robot}/alive/{service}"


def topic_for_key(key: str) -> Topic[Msg] | None:
    """The topic whose template matches a concrete key (for the recorder and replay)."""
    parts = key.split("/")
    for topic in ALL_TOPICS:
        tparts = topic.template.split("/")
        if len(tparts) == len(parts) and all(
            t.startswith("{") or t == p for t, p in zip(tparts, parts, strict=True)
        ):
            return topic
    return None
