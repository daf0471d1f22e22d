"""What each role may send on the bus, and the access rules the router and every peer enforce.

Each of the stack's processes logs in as its own role's user (``PROCESS_ROLES``: the plant,
gait, crd, mpc, recorder, dashboard), and a role may send exactly what its process sends
(``RIGHTS``): only the plant publishes ``state`` and serves push, reset and arm; only gait
publishes ``cmd/joints``, only mpc ``cmd/thrust``; each process its own ``health/*`` and
liveliness token; the operator's commands come from operators and the dashboard, which relays
its page's controls. Every role may engage the e-stop (``control/estop``), a viewer too, who
may send nothing else; its release (``control/estop/release``) is an operator's command.
``service`` is the role of
the tools that drive whole runs (``up``, ``run``, replay, the benches and evals): everything
under ``thrustwalk/**``. Everyone with a role observes everything.

The router denies by default and allows each role its rights (:func:`router_acl`). A peer
allows by default, since it cannot name the far end of the link it dialed to the router, and
denies each role what it may not send (:func:`peer_acl`): the complement of its rights within
the keys the stack uses, by user on the links it accepted and by Zenoh id (:data:`STACK_SLOTS`)
on the links it dialed, and everything to and from operators and viewers, who go through the
router. docs/security.md has the threat model.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from shared.config.zenoh_auth import Credentials, Role
from shared.topics import (
    ARM,
    CMD_JOINTS,
    CMD_THRUST,
    CONTROL_ESTOP,
    CONTROL_ESTOP_RELEASE,
    CONTROL_GAIT,
    CONTROL_MODE,
    CRD_PREDICTION,
    GAIT_PHASE,
    HEALTH,
    MPC_DIAGNOSTICS,
    PUSH,
    PUSH_REQUEST,
    RESET,
    ROOT,
    STATE,
    STATE_MPC,
    Topic,
    liveliness_key,
)

#: Every kind of message Zenoh's access control filters (zenoh 1.10).
ALL_MESSAGES = (
    "put",
    "delete",
    "declare_subscriber",
    "query",
    "declare_queryable",
    "reply",
    "liveliness_token",
    "declare_liveliness_subscriber",
    "liveliness_query",
)
OBSERVE_MESSAGES = ("declare_subscriber", "declare_liveliness_subscriber", "liveliness_query")
STACK_KEYS = (f"{ROOT}/**",)
ANY_ROBOT = "*"

#: The role each of the stack's processes logs in as (its user has the role's name).
PROCESS_ROLES: dict[str, Role] = {
    "sim": "plant",
    "hardware": "plant",
    "gait": "gait",
    "crd": "crd",
    "mpc": "mpc",
    "recorder": "recorder",
    "rerun": "recorder",
    "dashboard": "dashboard",
}
#: The roles of the stack's own processes.
PROCESS_ROLE_NAMES: tuple[Role, ...] = tuple(dict.fromkeys(PROCESS_ROLES.values()))

#: Each of the stack's processes' place among the smallest Zenoh ids (:func:`stack_zid`). Of
#: two peers the router's gossip introduces, the one with the greater id dials the other
#: (``zenoh.peer_autoconnect: greater-zid``), and a peer cannot name the far end of a link it
#: dialed. Holding the smallest ids, a process of the stack dials only processes of the stack
#: with a smaller place; every other node has a greater id and must dial it, and so log in.
#: The processes that act on the robot come first: the plant dials no one, mpc the plant only.
STACK_SLOTS: dict[str, int] = {
    "sim": 1,
    "hardware": 1,  # a plant: the sim or the hardware, never both
    "mpc": 2,
    "gait": 3,
    "crd": 4,
    "recorder": 5,
    "dashboard": 6,
    "rerun": 7,
}


def stack_zid(process: str) -> str:
    """The Zenoh id (hex) of the stack's ``process`` as a peer: ``slot`` * 2**120.

    Zenoh orders ids by their 16 little-endian bytes, least significant first, so the ids
    whose only non-zero byte is the last are the smallest there are: no node can take one
    below the plant's, and no node a free one while the stack's processes hold them.
    """
    return f"{STACK_SLOTS[process]:x}" + "0" * 30


def zid_order(zid: str) -> bytes:
    """``zid`` (hex) as Zenoh orders ids: its 16 little-endian bytes."""
    return int(zid, 16).to_bytes(16, "little")


def dialed_stack_zids(zid: str) -> dict[Role, list[str]]:
    """Per role, the stack's ids smaller than ``zid`` (any: "" = a random id, greater than
    them all): the stack's processes a peer with id ``zid`` dials itself."""
    own = zid_order(zid) if zid else b"\xff" * 16
    out: dict[Role, list[str]] = {}
    for process, role in PROCESS_ROLES.items():
        z = stack_zid(process)
        if zid_order(z) < own and z not in out.get(role, []):
            out.setdefault(role, []).append(z)
    return out


def _keys(*topics: Topic[Any]) -> tuple[str, ...]:
    return tuple(t.key(ANY_ROBOT) for t in topics)


_COMMANDS = _keys(PUSH, CONTROL_MODE, CONTROL_GAIT, CONTROL_ESTOP, CONTROL_ESTOP_RELEASE)
_QUERYABLES = tuple(s.key(ANY_ROBOT) for s in (PUSH_REQUEST, RESET, ARM))
_ESTOP = _keys(CONTROL_ESTOP)


@dataclass(frozen=True)
class Rights:
    """What a role may send, as concrete key expressions (any robot)."""

    put: tuple[str, ...] = ()  # keys it publishes
    serve: tuple[str, ...] = ()  # queryables it declares and answers
    query: tuple[str, ...] = ()  # queryables it asks

    def messages(self, role: Role) -> dict[str, tuple[str, ...]]:
        """Per message kind, the keys ``role`` may send it on (its processes' Health and
        liveliness tokens included)."""
        processes = [p for p, r in PROCESS_ROLES.items() if r == role]
        health = tuple(HEALTH.key(ANY_ROBOT, service=p) for p in processes)
        return {
            "put": (*self.put, *health),
            "declare_queryable": self.serve,
            "reply": self.serve,
            "query": self.query,
            "liveliness_token": tuple(liveliness_key(ANY_ROBOT, p) for p in processes),
        }


RIGHTS: dict[Role, Rights] = {
    "plant": Rights(put=(*_keys(STATE, STATE_MPC), *_ESTOP), serve=_QUERYABLES),
    "gait": Rights(put=(*_keys(CMD_JOINTS, GAIT_PHASE), *_ESTOP)),
    "crd": Rights(put=(*_keys(CRD_PREDICTION), *_ESTOP)),
    "mpc": Rights(put=(*_keys(CMD_THRUST, MPC_DIAGNOSTICS), *_ESTOP)),
    "recorder": Rights(put=_ESTOP),
    "dashboard": Rights(put=_COMMANDS, query=_QUERYABLES),
    "operator": Rights(put=_COMMANDS, query=_QUERYABLES),
    "viewer": Rights(put=_ESTOP),
}


def _universe() -> dict[str, tuple[str, ...]]:
    """Per message kind, every key the stack sends it on, and puts on its queryables' keys
    (the peers' deny lists' domain)."""
    out: dict[str, set[str]] = {"put": set(_QUERYABLES)}
    for role, rights in RIGHTS.items():
        for message, keys in rights.messages(role).items():
            out.setdefault(message, set()).update(keys)
    return {m: tuple(sorted(k)) for m, k in out.items()}


def _rule(rid: str, permission: str, flows: list[str], messages: Any, keys: Any) -> dict[str, Any]:
    return {
        "id": rid,
        "permission": permission,
        "flows": flows,
        "messages": list(messages),
        "key_exprs": list(keys),
    }


def _grouped(rid: str, permission: str, by_message: dict[str, tuple[str, ...]]) -> list[Any]:
    """Ingress rules ``rid/<keys>``, one per distinct key set (messages with no key: none)."""
    groups: dict[tuple[str, ...], list[str]] = {}
    for message, keys in by_message.items():
        if keys:
            groups.setdefault(tuple(sorted(keys)), []).append(message)
    return [
        _rule(f"{rid}-{i}", permission, ["ingress"], messages, keys)
        for i, (keys, messages) in enumerate(groups.items())
    ]


def _acl(
    creds: Credentials,
    default: str,
    rules: list[Any],
    rules_of: dict[Role, list[str]],
    *,
    zids: dict[Role, list[str]] | None = None,
) -> dict[str, Any] | None:
    """The ``access_control`` section: a subject per role that has users and rules, and one
    more per role in ``zids``, its processes' Zenoh ids (the links a peer dialed name no
    user), users or not."""
    subjects: list[dict[str, Any]] = []
    policies = []
    for role, ids in rules_of.items():
        own: list[str] = []
        if names := creds.names(role):
            subjects.append({"id": role, "usernames": names})
            own.append(role)
        if zids and zids.get(role):  # whether or not the role has users: the id has rights
            subjects.append({"id": f"{role}-zid", "zids": zids[role]})
            own.append(f"{role}-zid")
        if own and ids:
            policies.append({"id": role, "rules": ids, "subjects": own})
    if not subjects:
        return None
    used = {i for p in policies for i in p["rules"]}
    return {
        "enabled": True,
        "default_permission": default,
        "rules": [r for r in rules if r["id"] in used],
        "subjects": subjects,
        "policies": policies,
    }


def router_acl(creds: Credentials) -> dict[str, Any]:
    """The router's ``access_control``: deny by default, each role's rights allowed.

    Every node dials the router, so the router knows every link's user. What a role may send
    is checked on ingress; on egress the router delivers anything it admitted to any user
    with a role (a viewer receives what it subscribed to, an operator the replies to its
    queries).
    """
    rules = [
        _rule("service-send", "allow", ["ingress"], ALL_MESSAGES, STACK_KEYS),
        _rule("observe", "allow", ["ingress"], OBSERVE_MESSAGES, STACK_KEYS),
        _rule("deliver", "allow", ["egress"], ALL_MESSAGES, STACK_KEYS),
    ]
    rules_of: dict[Role, list[str]] = {"service": ["service-send", "deliver"]}
    for role, rights in RIGHTS.items():
        own = _grouped(f"{role}-send", "allow", rights.messages(role))
        rules += own
        rules_of[role] = [r["id"] for r in own] + ["observe", "deliver"]
    acl = _acl(creds, "deny", rules, rules_of)
    assert acl is not None  # a valid file has a user
    return acl


def peer_acl(creds: Credentials, zid: str = "") -> dict[str, Any] | None:
    """The ``access_control`` of a peer with Zenoh id ``zid``: each role of the stack denied
    what it may not send, by its user on the links the peer accepted and by its processes'
    Zenoh ids on the links it dialed; operators and viewers everything both ways.

    Zenoh's ``usrpwd`` names the user on the side that accepts a link only. A peer dials the
    router and, holding one of the smallest Zenoh ids (:data:`STACK_SLOTS`), only the stack's
    processes with a smaller one, so only their ids get rules: a node that takes such an id
    while its process is down gets that role's rights, at the processes above it, and no
    more (Zenoh lets a message that any of a link's subjects allows). The plant, the
    smallest, dials no one and has no rules by id: what commands the robot reaches it only
    from a user with the role. The router's link stays allowed, the default: the router
    enforces the roles of everything it forwards. Deny lists cover the keys the stack uses
    (``_universe``): a role's message on a key outside them, e.g. the Health of a process
    name the stack does not have, is not refused here (the router refuses it).
    """
    rules = [_rule("not-a-service", "deny", ["ingress", "egress"], ALL_MESSAGES, ("**",))]
    rules_of: dict[Role, list[str]] = {"operator": ["not-a-service"], "viewer": ["not-a-service"]}
    universe = _universe()
    for role in PROCESS_ROLE_NAMES:
        allowed = RIGHTS[role].messages(role)
        denied = {
            m: tuple(k for k in keys if k not in allowed.get(m, ())) for m, keys in universe.items()
        }
        own = _grouped(f"{role}-not-its-own", "deny", {**denied, "delete": universe["put"]})
        rules += own
        rules_of[role] = [r["id"] for r in own]
    return _acl(creds, "allow", rules, rules_of, zids=dialed_stack_zids(zid))
