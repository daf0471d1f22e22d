"""Who may command the robot: real router, real service process, real sessions on loopback.

A spy process with the service role (tests/integration/acl_spy.py) subscribes to every key
of the robot, serves every queryable and watches liveliness. Clients without credentials, with
a wrong password, with an unknown user or with the viewer role then put every key of the topic
table (every command and health key), query every queryable and declare a liveliness token,
through the router and directly on the spy's own port: nothing reaches the spy but the
viewer's e-stop engagement through the router. The operator
reaches exactly the commands, each role of the stack's processes exactly its own keys, the
service role everything; ``thrustwalk push`` is answered for the operator and not for the
viewer; ``thrustwalk echo`` as the viewer prints what the spy publishes.
"""

from __future__ import annotations

import os
import queue
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import msgspec
import pytest
import zenoh

from shared.config.zenoh import ZenohConfig, private_dictionary
from shared.config.zenoh_acl import stack_zid
from shared.config.zenoh_auth import (
    CREDENTIALS_ENV,
    Credentials,
    User,
    generate_credentials,
    write_credentials,
)
from shared.launcher import ProcessGroup, free_port, wait_for_tcp
from shared.topics import ALL_TOPICS, ARM, CONTROL_ESTOP, PUSH_REQUEST, RESET, liveliness_key
from tests.samples import samples

pytestmark = pytest.mark.integration
ROBOT = "acltest"
SERVICES = (PUSH_REQUEST, RESET, ARM)
#: Every key of the topic table (health once per service that reports it).
KEYS = sorted({t.key(ROBOT, service=s) for t in ALL_TOPICS for s in ("sim", "gait", "crd", "mpc")})
COMMAND_KEYS = sorted(k for k in KEYS if "/control/" in k or "/disturbance/" in k)
QUERY_KEYS = sorted(s.key(ROBOT) for s in SERVICES)
ESTOP_KEY = CONTROL_ESTOP.key(ROBOT)


@dataclass
class Attempt:
    """What one client did and what of it the spy saw."""

    refused: bool = False
    puts: dict[str, int] = field(default_factory=dict)
    queries: dict[str, int] = field(default_factory=dict)
    answered: list[str] = field(default_factory=list)
    alive: list[str] = field(default_factory=list)
    received: int = 0


class Spy:
    """The spy process and its stdout lines."""

    def __init__(self, router: str, listen: str, env: dict[str, str], process: str) -> None:
        self.listen = listen
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "tests.integration.acl_spy", router, listen, ROBOT, process],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
            env=env,
        )
        self.lines: queue.Queue[str] = queue.Queue()
        threading.Thread(target=self._pump, daemon=True).start()
        self.expect("READY")

    def _pump(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.put(line.rstrip("\n"))

    def expect(self, prefix: str, timeout_s: float = 30.0) -> str:
        deadline = time.monotonic() + timeout_s
        while (left := deadline - time.monotonic()) > 0:
            try:
                line = self.lines.get(timeout=left)
            except queue.Empty:
                break
            if line.startswith(prefix):
                return line
        raise AssertionError(f"the spy printed no {prefix!r} line within {timeout_s} s")

    def send(self, command: str) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.write(command + "\n")
        self.proc.stdin.flush()

    def counts(self) -> dict[str, Any]:
        self.send("report")
        out: dict[str, Any] = msgspec.json.decode(self.expect("COUNTS ").removeprefix("COUNTS "))
        return out

    def close(self) -> None:
        if self.proc.poll() is None:
            assert self.proc.stdin is not None
            self.proc.stdin.close()
            self.proc.wait(10)


@dataclass
class Net:
    router: str
    spy: Spy
    creds: Path
    wrong: Path
    env: dict[str, str]


@pytest.fixture(scope="module")
def net(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Net]:
    tmp = tmp_path_factory.mktemp("acl")
    creds = tmp / "credentials.yaml"
    good = generate_credentials()  # one user per role
    write_credentials(creds, good)
    wrong = tmp / "wrong.yaml"  # the same users with other passwords, and one unknown user
    users = {n: User(password="x" * 32, role=u.role) for n, u in good.users.items()}
    users["intruder"] = User(password="y" * 32, role="operator")
    write_credentials(wrong, Credentials(users=users))
    env = {**os.environ, CREDENTIALS_ENV: str(creds)}
    router = f"tcp/127.0.0.1:{free_port()}"
    group = ProcessGroup(out=None, env={CREDENTIALS_ENV: str(creds)})
    group.start_service("router", ["--set", f"zenoh.router_endpoint={router}"])
    try:
        wait_for_tcp(router, 30.0)
        spy = Spy(router, f"tcp/127.0.0.1:{free_port()}", env, "sim")  # the plant's Zenoh id
        try:
            yield Net(router, spy, creds, wrong, env)
        finally:
            spy.close()
    finally:
        group.stop()


def _payloads() -> dict[str, bytes]:
    by_type = samples()
    out: dict[str, bytes] = {}
    for key in KEYS:
        topic = next(t for t in ALL_TOPICS if t.key(ROBOT, service=key.rsplit("/", 1)[-1]) == key)
        out[key] = msgspec.json.encode(by_type[topic.msg_type])
    return out


def attempt(
    net: Net, cfg: ZenohConfig, spy: Spy | None = None, *, as_router: bool = False
) -> Attempt:
    """Open a session as ``cfg`` (``as_router``: the same node in Zenoh's router mode) and try
    every key, queryable and a liveliness token on ``spy`` (the module's, by default)."""
    spy = spy or net.spy
    before = spy.counts()
    try:
        session = _open_router(cfg) if as_router else cfg.open_session()
    except zenoh.ZError:
        return Attempt(refused=True)
    result = Attempt()
    received: list[str] = []

    def on_sample(sample: Any) -> None:
        if sample.payload.to_bytes() == b"{}":  # the spy's, not this client's own puts
            received.append(str(sample.key_expr))

    try:
        sub = session.declare_subscriber(f"thrustwalk/{ROBOT}/**", on_sample)
        token = session.liveliness().declare_token(liveliness_key(ROBOT, "intruder"))
        time.sleep(1.0)  # declarations propagate
        for _ in range(3):
            for key, payload in _payloads().items():
                session.put(key, payload, congestion_control=zenoh.CongestionControl.BLOCK)
        for key in QUERY_KEYS:
            for reply in session.get(key, payload=b"{}", timeout=1.5):
                if reply.ok is not None:
                    result.answered.append(key)
        spy.send("publish")
        spy.expect("PUBLISHED")
        time.sleep(1.0)
        result.received = len(received)
        token.undeclare()
        sub.undeclare()
    finally:
        session.close()
    after = spy.counts()
    result.puts = {
        k: n - before["put"].get(k, 0)
        for k, n in after["put"].items()
        if n > before["put"].get(k, 0)
    }
    result.queries = {
        k: n - before["query"].get(k, 0)
        for k, n in after["query"].items()
        if n > before["query"].get(k, 0)
    }
    declared = after["alive"].get("intruder", 0) - before["alive"].get("intruder", 0)
    result.alive = ["intruder"] if declared > 0 else []
    return result


def client(
    net: Net, user: str, *, wrong: bool = False, direct: bool = False, auth: bool = True
) -> ZenohConfig:
    """A client of the router (or, ``direct``, of the spy's own listening port)."""
    return ZenohConfig(
        router_endpoint=net.spy.listen if direct else net.router,
        mode="client",
        user=user,
        auth=auth,
        credentials=str(net.wrong if wrong else net.creds),
    )


@pytest.mark.parametrize("direct", [False, True], ids=["via-router", "direct-to-service"])
@pytest.mark.parametrize("who", ["no-credentials", "wrong-password", "unknown-user", "viewer"])
def test_an_unauthorised_client_reaches_no_service(net: Net, who: str, direct: bool) -> None:
    cfg = {
        "no-credentials": client(net, "service", auth=False, direct=direct),
        "wrong-password": client(net, "operator", wrong=True, direct=direct),
        "unknown-user": client(net, "intruder", wrong=True, direct=direct),
        "viewer": client(net, "viewer", direct=direct),
    }[who]
    got = attempt(net, cfg)
    if who == "viewer" and not direct:  # anyone may stop the robot, through the router
        assert got.puts == {ESTOP_KEY: 3}, got.puts
    else:
        assert got.puts == {}, f"{who} published to the service: {got.puts}"
    assert got.queries == {} and got.answered == [], f"{who} queried the service: {got.queries}"
    assert got.alive == [], f"{who} declared a liveliness token the service saw"
    if who != "viewer":
        assert got.refused, f"{who} opened a session"
    elif direct:  # a peer serves service users only; a viewer observes through the router
        assert got.received == 0
    else:
        assert got.received == 5  # the viewer may observe


def test_the_operator_reaches_the_commands_and_nothing_else(net: Net) -> None:
    got = attempt(net, client(net, "operator"))
    assert not got.refused
    assert sorted(got.puts) == COMMAND_KEYS and set(got.puts.values()) == {3}
    assert sorted(got.queries) == QUERY_KEYS and sorted(got.answered) == QUERY_KEYS
    assert got.alive == [] and got.received == 5
    direct = attempt(net, client(net, "operator", direct=True))  # only through the router
    assert direct.puts == {} and direct.queries == {} and direct.received == 0


def test_the_service_role_reaches_everything(net: Net) -> None:
    for direct in (False, True):
        got = attempt(net, client(net, "service", direct=direct))
        assert sorted(got.puts) == KEYS
        assert sorted(got.answered) == QUERY_KEYS
        assert got.alive == ["intruder"] and got.received == 5


def _open_router(cfg: ZenohConfig) -> Any:
    """``cfg``'s peer, but in router mode: a router that joins the stack's router."""
    with private_dictionary(cfg.load_credentials()) as dictionary:
        conf = cfg.to_zenoh(dictionary)
        conf.insert_json5("mode", '"router"')
        return zenoh.open(conf)


def peer(net: Net, user: str, zid: str) -> ZenohConfig:
    """A node that joins as a peer, as the stack's processes do, with Zenoh id ``zid``."""
    return ZenohConfig(
        router_endpoint=net.router,
        listen=(f"tcp/127.0.0.1:{free_port()}",),
        user=user,
        zid=zid,
        credentials=str(net.creds),
    )


#: Ids a node joining as a peer may choose: random; one with a zero lowest byte (below every
#: random id); the smallest the stack does not hold here (mpc's, its process not running); the
#: plant's, which the service holds.
PEER_IDS = {
    "random": "",
    "low": "100",
    "free-stack-id": stack_zid("mpc"),
    "taken": stack_zid("sim"),
}


@pytest.mark.parametrize("zid", sorted(PEER_IDS))
def test_a_credential_holder_joining_as_a_peer_is_never_dialed_by_the_service(
    net: Net, zid: str
) -> None:
    # The service holds the plant's id, the smallest: it dials no one, and the node's links
    # to it are the node's own, which name the viewer, who may send nothing there.
    got = attempt(net, peer(net, "viewer", PEER_IDS[zid]))
    assert got.puts in ({}, {ESTOP_KEY: 3}), got.puts  # a viewer may engage, via the router
    assert got.queries == {} and got.answered == [] and got.alive == []
    if zid == "taken":  # the router refuses a second node with the same id
        assert got.puts == {} and got.received == 0


def test_a_credential_holder_joining_as_a_router_is_never_dialed_by_the_service(net: Net) -> None:
    got = attempt(net, peer(net, "viewer", ""), as_router=True)
    assert got.puts in ({}, {ESTOP_KEY: 3}), got.puts  # a viewer may engage, via the router
    assert got.queries == {} and got.answered == [] and got.alive == []


def test_a_node_in_a_free_stack_id_gets_that_process_roles_rights_only(net: Net) -> None:
    # A service with a greater id (the recorder's) dials a node that took mpc's while mpc is
    # not running; on that link, which names no user, the id's role is all the node has.
    # The same on the link the node dials to that service itself: Zenoh lets what any of the
    # link's subjects allows, its viewer user's (nothing) or its id's (mpc's keys).
    spy = Spy(net.router, f"tcp/127.0.0.1:{free_port()}", net.env, "recorder")
    squatter = peer(net, "viewer", stack_zid("mpc"))
    try:
        dialed = attempt(net, squatter, spy)
        dialing = attempt(net, msgspec.structs.replace(squatter, router_endpoint=spy.listen), spy)
    finally:
        spy.close()
    mpc = sorted(f"thrustwalk/{ROBOT}/{k}" for k in ("cmd/thrust", "mpc/diagnostics",
                                                     "control/estop", "health/mpc"))  # fmt: skip
    for got in (dialed, dialing):
        assert sorted(got.puts) == mpc, got.puts
        assert got.queries == {} and got.answered == []


#: What each role of the stack's processes may put, of the topic table's keys.
OWN_PUTS = {
    "plant": ("state", "state/mpc_rate", "control/estop", "health/sim"),
    "gait": ("cmd/joints", "gait/phase", "control/estop", "health/gait"),
    "crd": ("crd/prediction", "control/estop", "health/crd"),
    "mpc": ("cmd/thrust", "mpc/diagnostics", "control/estop", "health/mpc"),
    "recorder": ("control/estop",),
    "dashboard": tuple(k.removeprefix(f"thrustwalk/{ROBOT}/") for k in COMMAND_KEYS),
}


@pytest.mark.parametrize("direct", [False, True], ids=["via-router", "direct-to-service"])
@pytest.mark.parametrize("role", sorted(OWN_PUTS))
def test_each_process_role_reaches_only_its_own_keys(net: Net, role: str, direct: bool) -> None:
    got = attempt(net, client(net, role, direct=direct))
    assert not got.refused
    assert sorted(got.puts) == sorted(f"thrustwalk/{ROBOT}/{k}" for k in OWN_PUTS[role])
    want_queries = QUERY_KEYS if role == "dashboard" else []
    assert sorted(got.queries) == want_queries and sorted(got.answered) == want_queries
    assert got.received == 5  # every role of the stack observes
    if not direct:  # a peer refuses the keys the stack uses; alive/intruder is the router's
        assert got.alive == []


def _push(net: Net, user: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "thrustwalk.cli.main", "push", "--force", "0,15,0",
         "--duration", "0.5", "--robot", ROBOT, "--timeout", "2",
         "--set", f"zenoh.router_endpoint={net.router}", "--set", f"zenoh.operator_user={user}"],
        env=net.env, capture_output=True, text=True, timeout=60, check=False,
    )  # fmt: skip


def test_thrustwalk_push_needs_the_operator(net: Net) -> None:
    viewer = _push(net, "viewer")
    assert viewer.returncode == 1 and "no answer" in viewer.stdout, viewer.stdout
    operator = _push(net, "operator")
    assert operator.returncode == 0 and "accepted spy" in operator.stdout, operator.stdout


def test_echo_shows_a_viewer_what_the_stack_publishes(net: Net) -> None:
    # A viewer observes: what the peers publish reaches it through the router, which delivers
    # to every user with a role, and never over a link to a peer, which refuses viewers.
    echo = subprocess.Popen(
        [sys.executable, "-m", "thrustwalk.cli.main", "echo", "state", "--count", "1",
         "--set", f"robot={ROBOT}", "--set", f"zenoh.router_endpoint={net.router}",
         "--set", "zenoh.user=viewer", "--log-level", "WARNING"],
        env=net.env, stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 30.0
        while echo.poll() is None and time.monotonic() < deadline:
            net.spy.send("publish")
            net.spy.expect("PUBLISHED")
            time.sleep(0.2)
    finally:
        if echo.poll() is None:
            echo.kill()
        out, _ = echo.communicate(timeout=30)
    assert echo.returncode == 0, "echo printed no state within 30 s"
    assert out.startswith(f"thrustwalk/{ROBOT}/state "), out
