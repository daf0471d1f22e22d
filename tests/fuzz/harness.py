"""The services' real shells and cores on an in-process stand-in for a Zenoh session.

``FakeSession`` records what a :class:`shared.bus.Bus` declares (subscribers, queryables,
publishers, liveliness) instead of talking to Zenoh, so a payload can be handed to exactly the
callbacks Zenoh would call for its key: the bus's own decode, drop counting and handler, then
the service's handler and core. Nothing is stubbed below the session.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from shared.bus import Bus
from shared.config import StackConfig
from shared.runtime import ServiceBase, ServiceContext


@dataclass
class _Payload:
    data: bytes

    def to_bytes(self) -> bytes:
        return self.data


@dataclass
class Sample:
    """What a subscriber callback receives."""

    key_expr: str
    payload: _Payload


@dataclass
class Query:
    """What a queryable callback receives; records the answer."""

    key_expr: str
    payload: _Payload | None
    replies: list[bytes] = field(default_factory=list)
    errors: list[bytes] = field(default_factory=list)

    def reply(self, _key: str, payload: bytes) -> None:
        self.replies.append(payload)

    def reply_err(self, payload: bytes) -> None:
        self.errors.append(payload)


class _Entity:
    def __init__(self, owner: FakeSession, key: str) -> None:
        self.owner, self.key = owner, key

    def put(self, payload: bytes) -> None:
        self.owner.published.append((self.key, bytes(payload)))

    def undeclare(self) -> None:
        pass

    def try_recv(self) -> None:
        return None


class _Liveliness:
    def __init__(self, owner: FakeSession) -> None:
        self.owner = owner

    def declare_token(self, key: str) -> _Entity:
        return _Entity(self.owner, key)

    def get(self, _key: str, timeout: float = 1.0) -> list[Any]:
        return []

    def declare_subscriber(self, key: str, _handler: Any, history: bool = False) -> _Entity:
        return _Entity(self.owner, key)


class FakeSession:
    """Records declarations; ``deliver`` / ``query`` call the callbacks for a concrete key."""

    def __init__(self) -> None:
        self.subscribers: list[tuple[str, Callable[[Any], None]]] = []
        self.queryables: list[tuple[str, Callable[[Any], None]]] = []
        self.published: list[tuple[str, bytes]] = []
        self.keep_published = False

    def declare_subscriber(self, key: str, handler: Any) -> _Entity:
        if callable(handler):
            self.subscribers.append((key, handler))
        return _Entity(self, key)

    def declare_queryable(self, key: str, handler: Callable[[Any], None]) -> _Entity:
        self.queryables.append((key, handler))
        return _Entity(self, key)

    def declare_publisher(self, key: str, **_kw: Any) -> _Entity:
        return _Entity(self, key)

    def liveliness(self) -> _Liveliness:
        return _Liveliness(self)

    def close(self) -> None:
        pass

    def subscribed(self, key: str) -> list[Callable[[Any], None]]:
        """The callbacks Zenoh would call for a sample on ``key`` (``**`` / ``*`` matched)."""
        return [cb for k, cb in self.subscribers if key_matches(k, key)]

    def deliver(self, key: str, payload: bytes) -> int:
        """Hand ``payload`` to every subscriber of ``key``; how many took it."""
        callbacks = self.subscribed(key)
        for cb in callbacks:
            cb(Sample(key, _Payload(payload)))
        if not self.keep_published:
            self.published.clear()
        return len(callbacks)

    def query(self, key: str, payload: bytes) -> list[Query]:
        """Send ``payload`` as a query to every queryable of ``key``."""
        out = []
        for k, cb in self.queryables:
            if key_matches(k, key):
                q = Query(key, _Payload(payload))
                cb(q)
                out.append(q)
        return out


def key_matches(pattern: str, key: str) -> bool:
    """Zenoh key-expression matching for the ``*`` and trailing ``**`` the stack uses."""
    pp, kp = pattern.split("/"), key.split("/")
    for i, part in enumerate(pp):
        if part == "**":
            return True
        if i >= len(kp) or (part != "*" and part != kp[i]):
            return False
    return len(pp) == len(kp)


def build(
    name: str, cfg: StackConfig, factory: Callable[[ServiceContext], ServiceBase]
) -> tuple[ServiceBase, FakeSession, ServiceContext]:
    """``factory`` (a service class) on a fresh bus over a :class:`FakeSession`."""
    session = FakeSession()
    ctx = ServiceContext(name=name, cfg=cfg, bus=Bus(session, cfg.robot))
    return factory(ctx), session, ctx
