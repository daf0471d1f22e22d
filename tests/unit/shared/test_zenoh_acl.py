"""The access rules each node gets: every role may send exactly what its processes send.

The expected rights are written out here, apart from ``shared.config.zenoh_acl``'s table, and
checked against the generated ``access_control`` sections through a small model of how Zenoh
evaluates them (a subject's rules of the flow and message; a key matches a rule's key
expression chunk by chunk, ``*`` one chunk, ``**`` any; with default deny a message passes iff
an allow rule matches, with default allow iff no deny rule does). The real router and peers
are checked in tests/integration/test_router_access.py.
"""

from __future__ import annotations

import random
from typing import Any

import pytest

from shared.config.zenoh import ZenohConfig
from shared.config.zenoh_acl import (
    PROCESS_ROLES,
    STACK_SLOTS,
    dialed_stack_zids,
    peer_acl,
    router_acl,
    stack_zid,
    zid_order,
)
from shared.config.zenoh_auth import ROLES, Role, generate_credentials

R = "thrustwalk/bot"
SEND = ("put", "query", "declare_queryable", "reply")  # what could be sent on a queryable key
PROCESSES = ("sim", "hardware", "gait", "crd", "mpc", "recorder", "rerun", "dashboard")
TOPICS = ("state", "state/mpc_rate", "cmd/joints", "cmd/thrust", "crd/prediction",
          "mpc/diagnostics", "gait/phase", "disturbance/push", "control/mode", "control/gait",
          "control/estop", "control/estop/release")  # fmt: skip
QUERYABLES = ("disturbance/push_request", "control/reset", "control/arm")
COMMANDS = {"disturbance/push", "control/mode", "control/gait", "control/estop",
            "control/estop/release"}  # fmt: skip


def _own(*processes: str) -> set[tuple[str, str]]:
    return {("put", f"health/{p}") for p in processes} | {
        ("liveliness_token", f"alive/{p}") for p in processes
    }


def _puts(*keys: str) -> set[tuple[str, str]]:
    return {("put", k) for k in keys}


SERVE = {(m, q) for q in QUERYABLES for m in ("declare_queryable", "reply")}
ASK = {("query", q) for q in QUERYABLES}
EXPECTED: dict[str, set[tuple[str, str]]] = {
    "plant": _puts("state", "state/mpc_rate", "control/estop") | SERVE | _own("sim", "hardware"),
    "gait": _puts("cmd/joints", "gait/phase", "control/estop") | _own("gait"),
    "crd": _puts("crd/prediction", "control/estop") | _own("crd"),
    "mpc": _puts("cmd/thrust", "mpc/diagnostics", "control/estop") | _own("mpc"),
    "recorder": _puts("control/estop") | _own("recorder", "rerun"),
    "dashboard": _puts(*COMMANDS) | ASK | _own("dashboard"),
    "operator": _puts(*COMMANDS) | ASK,
    "viewer": _puts("control/estop"),
}
EVERY = {("put", t) for t in TOPICS} | {(m, q) for q in QUERYABLES for m in SEND}
EVERY |= {("put", f"health/{p}") for p in PROCESSES}
EVERY |= {("liveliness_token", f"alive/{p}") for p in PROCESSES}


def _matches(pattern: str, key: str) -> bool:
    p, k = pattern.split("/"), key.split("/")
    if not p:
        return not k
    if p[0] == "**":
        return any(_matches("/".join(p[1:]), "/".join(k[i:])) for i in range(len(k) + 1))
    if not k or (p[0] != "*" and p[0] != k[0]):
        return False
    return (len(p) == 1 and len(k) == 1) or (
        len(p) > 1 and len(k) > 1 and _matches("/".join(p[1:]), "/".join(k[1:]))
    )


def _subject_passes(acl: dict[str, Any], subject: str, flow: str, message: str, key: str) -> bool:
    ids = {r for p in acl["policies"] if subject in p["subjects"] for r in p["rules"]}
    hits = [
        r["permission"]
        for r in acl["rules"]
        if r["id"] in ids
        and flow in r["flows"]
        and message in r["messages"]
        and any(_matches(e, key) for e in r["key_exprs"])
    ]
    if acl["default_permission"] == "deny":
        return "allow" in hits
    return "deny" not in hits


def passes(  # noqa: PLR0917 (the link, then the message)
    acl: dict[str, Any] | None, user: str, flow: str, message: str, key: str, zid: str = ""
) -> bool:
    """Whether ``acl`` lets ``message`` on ``key`` from (ingress) or to (egress) the far end
    of a link that names ``user`` ("": a link this node dialed) and has Zenoh id ``zid``.

    A link matches each subject whose user or id it has, and a message passes when any of
    them lets it (as a real peer does: tests/integration/test_router_access.py).
    """
    if acl is None:
        return True
    subjects = [
        s["id"]
        for s in acl["subjects"]
        if user in (s.get("usernames") or ()) or zid in (s.get("zids") or ())
    ]
    if not subjects:
        return bool(acl["default_permission"] == "allow")
    return any(_subject_passes(acl, s, flow, message, key) for s in subjects)


CREDS = generate_credentials()


@pytest.mark.parametrize("role", sorted(EXPECTED))
def test_the_router_lets_each_role_send_exactly_its_own(role: str) -> None:
    acl = router_acl(CREDS)
    assert acl["default_permission"] == "deny"
    sent = {(m, k) for m, k in EVERY if passes(acl, role, "ingress", m, f"{R}/{k}")}
    assert sent == EXPECTED[role]
    for observe in ("declare_subscriber", "liveliness_query", "declare_liveliness_subscriber"):
        assert passes(acl, role, "ingress", observe, f"{R}/state")
    assert passes(acl, role, "egress", "put", f"{R}/state")  # everything admitted is delivered
    assert not passes(acl, role, "ingress", "put", "outside/thrustwalk")


def test_the_router_lets_the_tools_role_send_everything_and_strangers_nothing() -> None:
    acl = router_acl(CREDS)
    assert all(passes(acl, "service", "ingress", m, f"{R}/{k}") for m, k in EVERY)
    assert not any(passes(acl, "intruder", "ingress", m, f"{R}/{k}") for m, k in EVERY)


@pytest.mark.parametrize("role", sorted(set(PROCESS_ROLES.values())))
def test_a_peer_refuses_on_its_links_what_a_role_may_not_send(role: str) -> None:
    acl = peer_acl(CREDS)
    assert acl is not None and acl["default_permission"] == "allow"
    sent = {(m, k) for m, k in EVERY if passes(acl, role, "ingress", m, f"{R}/{k}")}
    assert sent == EXPECTED[role]
    assert passes(acl, role, "ingress", "declare_subscriber", f"{R}/**")
    assert not passes(acl, role, "ingress", "delete", f"{R}/state")


def test_a_peer_refuses_operators_and_viewers_both_ways_and_allows_unnamed_links() -> None:
    acl = peer_acl(CREDS)
    for user in ("operator", "viewer"):
        for flow in ("ingress", "egress"):
            assert not passes(acl, user, flow, "put", f"{R}/control/estop")
            assert not passes(acl, user, flow, "declare_subscriber", f"{R}/state")
    # a link the peer dialed has no user: only the default applies
    assert all(passes(acl, "", "ingress", m, f"{R}/{k}") for m, k in EVERY)
    assert all(passes(acl, "service", "ingress", m, f"{R}/{k}") for m, k in EVERY)


def test_roles_without_users_get_no_subject_but_their_ids_keep_their_rules() -> None:
    acl = router_acl(generate_credentials({"svc": "service"}))
    assert [s["id"] for s in acl["subjects"]] == ["service"]
    assert peer_acl(generate_credentials({"only": "service"}), stack_zid("sim")) is None
    # a stack without an mpc user: the id mpc would hold still has mpc's rights only
    users: dict[str, Role] = {r: r for r in ROLES if r != "mpc"}
    gait = peer_acl(generate_credentials(users), stack_zid("gait"))
    mpc = stack_zid("mpc")
    sent = {(m, k) for m, k in EVERY if passes(gait, "", "ingress", m, f"{R}/{k}", mpc)}
    assert sent == EXPECTED["mpc"]


@pytest.mark.parametrize("process", PROCESSES)
def test_each_process_of_the_stack_logs_in_as_its_role(process: str) -> None:
    role: Role = PROCESS_ROLES[process]
    assert role in ROLES and ZenohConfig().for_process(process).login == role
    assert ZenohConfig(user="alice").for_process(process).login == "alice"
    assert ZenohConfig().for_process("up").login == "service"


def test_the_stacks_ids_are_the_smallest_zenoh_has_in_its_own_order() -> None:
    rng = random.Random(7)
    others = ["1", "100", "1" + "0" * 29, "f" * 32, "8" + "0" * 30]
    others += [f"{rng.getrandbits(128) | 1:x}" for _ in range(1000)]
    ours = sorted({stack_zid(p) for p in STACK_SLOTS}, key=zid_order)
    assert [int(z, 16) >> 120 for z in ours] == list(range(1, len(ours) + 1))
    assert max(map(zid_order, ours)) < min(map(zid_order, others))


def test_a_peer_has_rules_by_id_for_the_stacks_processes_it_dials_only() -> None:
    assert dialed_stack_zids(stack_zid("sim")) == {}  # the plant dials no one
    assert dialed_stack_zids(stack_zid("mpc")) == {"plant": [stack_zid("sim")]}
    assert set(dialed_stack_zids(stack_zid("dashboard"))) == {"plant", "mpc", "gait", "crd",
                                                             "recorder"}  # fmt: skip
    assert set(dialed_stack_zids("")) == set(PROCESS_ROLES.values())  # a random id: all


@pytest.mark.parametrize("role", sorted(set(PROCESS_ROLES.values())))
def test_on_a_link_it_dialed_a_peer_lets_the_ids_role_send_exactly_its_own(role: str) -> None:
    acl = peer_acl(CREDS)  # a random id, above the stack's: it dials every process
    zid = stack_zid(next(p for p, r in PROCESS_ROLES.items() if r == role))
    sent = {(m, k) for m, k in EVERY if passes(acl, "", "ingress", m, f"{R}/{k}", zid)}
    assert sent == EXPECTED[role]
    # the same id on a link a viewer dialed: the id's role, as Zenoh allows any subject's
    viewer = {(m, k) for m, k in EVERY if passes(acl, "viewer", "ingress", m, f"{R}/{k}", zid)}
    assert viewer == EXPECTED[role]


def test_the_plant_takes_commands_by_user_only() -> None:
    acl = peer_acl(CREDS, stack_zid("sim"))
    assert acl is not None and not any("zids" in s for s in acl["subjects"])
    for process in STACK_SLOTS:  # whatever id a viewer's node claims, it may send nothing
        zid = stack_zid(process)
        assert not any(passes(acl, "viewer", "ingress", m, f"{R}/{k}", zid) for m, k in EVERY)
