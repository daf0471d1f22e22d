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
allows by default, since it cannot name the far end of a link it dialed itself, and on every
link it accepted denies each role what it may not send (:func:`peer_acl`): the complement of
its rights within the keys the stack uses, and everything to and from operators and viewers,
who go through the router. docs/security.md has the threat model.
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
    creds: Credentials, default: str, rules: list[Any], rules_of: dict[Role, list[str]]
) -> dict[str, Any] | None:
    """The ``access_control`` section: a subject per role that has users and rules."""
    subjects, policies = [], []
    for role, ids in rules_of.items():
        names = creds.names(role)
        if names and ids:
            subjects.append({"id": role, "usernames": names})
            policies.append({"id": role, "rules": ids, "subjects": [role]})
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


def peer_acl(creds: Credentials) -> dict[str, Any] | None:
    """A service peer's ``access_control``: on the links it accepted, each role of the stack
    denied what it may not send, operators and viewers everything both ways.

    Zenoh's ``usrpwd`` names the user on the side that accepts a link only, so a peer cannot
    name the far end of a link it dialed itself (the router, a service the router's gossip
    told it of): those stay allowed, the default. Deny lists cover the keys the stack uses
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
    return _acl(creds, "allow", rules, rules_of)
