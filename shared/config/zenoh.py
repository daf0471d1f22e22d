"""How a process joins the Zenoh network: one place for mode, endpoints, scouting and who it is."""

from __future__ import annotations

import json
import logging
import os
import re
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Literal

import msgspec
import zenoh

from shared.config.base import Config
from shared.config.zenoh_acl import PROCESS_ROLES, peer_acl, stack_zid
from shared.config.zenoh_auth import (
    Credentials,
    credentials_path,
    load_credentials,
    readable_by_others,
)

log = logging.getLogger(__name__)
_WARNED: set[Path] = set()
_ZID = re.compile(r"[1-9a-f][0-9a-f]{0,31}")
ONE_PROCESS_ZID = (
    "zenoh.zid names one process's Zenoh id, and this starts several, which would all take it "
    "(leave it empty: each of the stack's processes takes its own)"
)


@contextmanager
def private_dictionary(creds: Credentials) -> Iterator[str]:
    """Zenoh's ``usrpwd`` dictionary in a temporary file only this user can read, removed on
    exit (Zenoh reads it once, when the session opens)."""
    fd, path = tempfile.mkstemp(prefix="thrustwalk-zenoh-", suffix=".txt")
    try:
        with os.fdopen(fd, "w") as f:
            f.write(creds.dictionary())
        yield path
    finally:
        Path(path).unlink(missing_ok=True)


class ZenohConfig(Config, frozen=True, kw_only=True):
    """Transport settings shared by every service (and by the router it connects to).

    Services are peers that connect to the router's endpoint and listen on an ephemeral
    loopback port, so after discovery through the router they talk to each other directly;
    their Zenoh ids decide which of two dials the other (``zid``, docs/security.md).
    Multicast scouting is off: every endpoint is explicit. With ``auth`` every node logs in
    (usrpwd) and every node that accepts links enforces access rules (docs/security.md).
    """

    router_endpoint: str = "tcp/127.0.0.1:7447"
    mode: Literal["peer", "client"] = "peer"
    listen: tuple[str, ...] = ("tcp/127.0.0.1:0",)
    router_config: str = "zenoh/router.json5"  # relative to the configs directory
    # Zenoh's low-latency unicast transport (no batching thread; QoS off, which it needs). It
    # holds one link per pair of nodes and is negotiated per link (a link to a node without it
    # is a default one), so every process of one network should agree, the router included.
    # Off: with it, a process joining a running stack deadlocks inside Zenoh about once in 70
    # joins (a gossip reply sent while the routing tables are locked), for ~25 us less round
    # trip (docs/architecture.md "Transport", ``python -m thrustwalk.benchmarks.peer_joins``).
    lowlatency: bool = False
    # Which of two peers that learn of each other through the router's gossip dials the other:
    # "always" (Zenoh's default: both, possibly at once) or "greater-zid" (only the one with the
    # greater Zenoh id). With lowlatency, two simultaneous dials make each side refuse the
    # second link and both links close: the route is lost (docs/architecture.md "Transport",
    # ``python -m thrustwalk.benchmarks.peer_routes``), so lowlatency peers need "greater-zid".
    peer_autoconnect: Literal["always", "greater-zid"] = "greater-zid"
    # Authentication (Zenoh usrpwd) and access control (docs/security.md). On: every process
    # logs in as ``user`` with its password from the credentials file, the router enforces
    # each role's rights, and every peer refuses links from identified non-service users.
    auth: bool = True
    # This process's user in the credentials file; "" = its own: each of the stack's processes
    # logs in as its role's user (shared.config.zenoh_acl.PROCESS_ROLES: sim and hardware as
    # "plant", gait as "gait", ...), any other program as "service".
    user: str = ""
    # The user the command-line tools that command the robot (push, estop, arm) log in as.
    operator_user: str = "operator"
    # The credentials file (outside the repository); "" = $THRUSTWALK_ZENOH_CREDENTIALS, else
    # ~/.config/thrustwalk/zenoh_credentials.yml (shared.config.zenoh_auth).
    credentials: str = ""
    # This process's Zenoh id, in hex as Zenoh writes it, for a process started on its own
    # (`up` and `run` refuse it); "" = a peer of the stack's processes takes its own among the
    # smallest ids (shared.config.zenoh_acl.stack_zid), which keeps it from dialing nodes
    # outside the stack; any other node a random one.
    zid: str = ""

    def __post_init__(self) -> None:
        if self.mode == "peer" and self.peer_autoconnect != "greater-zid":
            if self.lowlatency:
                raise ValueError(
                    "zenoh.lowlatency with zenoh.mode=peer needs "
                    "zenoh.peer_autoconnect=greater-zid: peers that dial each other at once "
                    "lose their route (zenoh 1.10.2)"
                )
            if self.auth:
                raise ValueError(
                    "zenoh.auth with zenoh.mode=peer needs zenoh.peer_autoconnect=greater-zid: "
                    "a peer would dial any node the router introduces, and cannot tell who "
                    "is at the far end of a link it dialed (docs/security.md)"
                )
        if self.zid and not _ZID.fullmatch(self.zid):
            raise ValueError(
                f"zenoh.zid {self.zid!r}: a Zenoh id is 1 to 32 lowercase hex digits, "
                "not 0 and without leading zeros"
            )

    def apply_transport(self, conf: Any) -> None:
        """Set the transport options every process (router included) must share."""
        conf.insert_json5("scouting/multicast/enabled", "false")
        if self.lowlatency:
            conf.insert_json5("transport/unicast/lowlatency", "true")
            conf.insert_json5("transport/unicast/qos/enabled", "false")
        if self.peer_autoconnect != "always":
            strategy = {"peer": {"to_router": "always", "to_peer": self.peer_autoconnect}}
            conf.insert_json5("scouting/gossip/autoconnect_strategy", json.dumps(strategy))

    @property
    def login(self) -> str:
        """The user this config logs in as (``user``, else ``service``)."""
        return self.user or "service"

    def for_process(self, name: str) -> ZenohConfig:
        """This config for the stack's process ``name``: its role's user and, as a peer, its
        own Zenoh id, unless ``user`` or ``zid`` says otherwise."""
        if name not in PROCESS_ROLES:
            return self
        zid = self.zid or (stack_zid(name) if self.mode == "peer" else "")
        return msgspec.structs.replace(self, user=self.user or PROCESS_ROLES[name], zid=zid)

    def as_client(self) -> ZenohConfig:
        """This config as a client of the router: every link it has is one the router
        checked, and it dials no peer."""
        return msgspec.structs.replace(self, mode="client")

    def as_operator(self) -> ZenohConfig:
        """This config for a command-line tool that commands the robot: a client of the
        router, logged in as ``operator_user``."""
        return msgspec.structs.replace(self.as_client(), user=self.operator_user)

    def load_credentials(self) -> Credentials:
        """The credentials file's users (CredentialsError when missing or invalid)."""
        path = credentials_path(self.credentials)
        creds = load_credentials(path)
        if path not in _WARNED and readable_by_others(path):
            _WARNED.add(path)
            log.warning("%s is readable by other users: chmod 600 it", path)
        return creds

    def check_credentials(self) -> None:
        """Before any session: with ``auth``, the credentials file loads and holds ``user``
        (CredentialsError, a one-line reason, otherwise)."""
        if self.auth:
            self.load_credentials().user(self.login)

    def apply_auth(
        self,
        conf: Any,
        creds: Credentials,
        dictionary_file: str | None,
        acl: dict[str, Any] | None,
    ) -> None:
        """Log in as ``user``; a node that accepts links also checks them against
        ``dictionary_file`` and enforces ``acl``."""
        usrpwd = {"user": self.login, "password": creds.user(self.login).password}
        if dictionary_file is not None:
            usrpwd["dictionary_file"] = dictionary_file
        conf.insert_json5("transport/auth/usrpwd", json.dumps(usrpwd))
        if acl is not None:
            conf.insert_json5("access_control", json.dumps(acl))

    def to_zenoh(self, dictionary_file: str | None = None) -> Any:
        """A ``zenoh.Config`` for a service process. With ``auth`` a peer, which accepts
        links, needs the ``usrpwd`` dictionary in ``dictionary_file`` (``open_session``
        writes one)."""
        conf = zenoh.Config()
        conf.insert_json5("mode", json.dumps(self.mode))
        if self.zid:
            conf.insert_json5("id", json.dumps(self.zid))
        conf.insert_json5("connect/endpoints", json.dumps([self.router_endpoint]))
        if self.mode == "peer":
            conf.insert_json5("listen/endpoints", json.dumps(list(self.listen)))
        self.apply_transport(conf)
        if self.auth:
            creds = self.load_credentials()
            if self.mode == "peer":
                if dictionary_file is None:
                    raise ValueError("a peer with zenoh.auth needs its usrpwd dictionary file")
                self.apply_auth(conf, creds, dictionary_file, peer_acl(creds, self.zid))
            else:
                self.apply_auth(conf, creds, None, None)
        return conf

    def open_session(self) -> Any:
        """Open this process's Zenoh session (``zenoh.ZError`` when the router refuses it)."""
        if not (self.auth and self.mode == "peer"):
            return zenoh.open(self.to_zenoh())
        with private_dictionary(self.load_credentials()) as path:
            return zenoh.open(self.to_zenoh(path))
