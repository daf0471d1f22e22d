"""A typed publish/subscribe/query bus over one Zenoh session.

Every payload is a msgspec JSON message (shared.messages) on a key from shared.topics. The bus
decodes and validates before a handler sees anything; a payload that fails (larger than
``MAX_PAYLOAD_BYTES``, bad JSON, wrong type or length, NaN/Inf, out of range) is dropped,
counted per ``topic:kind`` and logged: the first of each kind, then at most one line per kind
every ``LOG_EVERY_S`` with the count since (a flood of bad input cannot flood the log).
A handler that raises is counted the same way: nothing raises into Zenoh's threads.

Callbacks run on Zenoh threads. Handlers registered with the same ``lock`` never run
concurrently, which is how a service keeps its core single-threaded without a queue hop.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any, Generic, TypeVar

import msgspec
import zenoh

from shared.config.zenoh import ZenohConfig
from shared.messages import EStop, Msg, RobotState
from shared.topics import (
    ROOT,
    STATE,
    STATE_MPC,
    Service,
    Topic,
    estop_topic,
    liveliness_key,
)

M = TypeVar("M", bound=Msg)
R = TypeVar("R", bound=Msg)
log = logging.getLogger(__name__)
#: Larger payloads are dropped undecoded (``too_large``): the largest message, a RobotState or a
#: Health, is a few kB of JSON.
MAX_PAYLOAD_BYTES = 64 * 1024
#: After the first drop of a kind is logged, at most one line per kind this often [s].
LOG_EVERY_S = 10.0


class DropCounter:
    """Thread-safe counts of dropped inputs, keyed ``"<topic>:<kind>"``; logs the first of each
    key, then at most one line per key every ``LOG_EVERY_S`` (with the count since)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._counts: dict[str, int] = {}
        self._logged: dict[str, tuple[float, int]] = {}  # key -> (monotonic s, count) at its log

    def count(self, topic: str, kind: str, detail: str = "") -> None:
        """Count one drop of ``kind`` on ``topic`` (logged rate-limited, see the class)."""
        key = f"{topic}:{kind}"
        with self._lock:
            n = self._counts.get(key, 0) + 1
            self._counts[key] = n
            if n > 1:
                last_s, last_n = self._logged[key]
                now = time.monotonic()
                if now - last_s < LOG_EVERY_S:
                    return
                self._logged[key] = (now, n)
            else:
                self._logged[key] = (time.monotonic(), n)
        if n == 1:
            log.warning(
                "dropped %s on %s (%s); further ones are counted, logged every %g s at most",
                kind,
                topic,
                detail[:200],
                LOG_EVERY_S,
            )
        else:
            log.warning("dropped %d more %s on %s (%s)", n - last_n, kind, topic, detail[:200])

    def snapshot(self) -> dict[str, int]:
        """A copy of the counters."""
        with self._lock:
            return dict(self._counts)

    def total(self) -> int:
        """Sum of every counter."""
        with self._lock:
            return sum(self._counts.values())


def classify_decode_error(err: Exception) -> str:
    """Map a decode error to a drop kind: ``nonfinite``, ``length``, ``range`` or ``decode``."""
    text = str(err)
    # msgspec encodes NaN as null and parses 1e999 as out of range: both are non-finite floats.
    if "must be finite" in text or "Number out of range" in text or "got `null`" in text:
        return "nonfinite"
    if "length" in text:
        return "length"
    if ">" in text or "<" in text:
        return "range"
    return "decode"


class Publisher(Generic[M]):
    """A declared Zenoh publisher for one concrete key of a topic."""

    def __init__(self, pub: Any, key: str) -> None:
        self._pub = pub
        self.key = key
        self._encode = msgspec.json.Encoder().encode

    def put(self, msg: M) -> None:
        """Encode and publish ``msg``."""
        self._pub.put(self._encode(msg))

    def put_encoded(self, payload: bytes) -> None:
        """Publish a payload that is already ``msgspec.json``-encoded (one encode, two keys)."""
        self._pub.put(payload)


class StatePublisher:
    """The plant's RobotState on its two keys: every tick on ``STATE``, and the ticks the MPC
    runs (``tick % every_ticks == 0``) also on ``STATE_MPC``, which goes out first (the
    crd -> mpc chain is the longer one). One encode for both keys."""

    def __init__(self, full: Publisher[RobotState], mpc: Publisher[RobotState], every: int) -> None:
        if every < 1:
            raise ValueError(f"every_ticks must be >= 1, got {every}")
        self._full = full
        self._mpc = mpc
        self._every = every
        self._encode = msgspec.json.Encoder().encode

    def put(self, state: RobotState) -> None:
        """Publish ``state`` on ``STATE``, and on ``STATE_MPC`` when its tick is an MPC tick."""
        payload = self._encode(state)
        if state.tick % self._every == 0:
            self._mpc.put_encoded(payload)
        self._full.put_encoded(payload)


class Latest(Generic[M]):
    """Holds the newest message of a subscription, and when it arrived (monotonic seconds)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._value: M | None = None
        self._stamp = 0.0
        self.count = 0

    def set(self, value: M) -> None:
        """Store ``value`` as the newest."""
        with self._lock:
            self._value = value
            self._stamp = time.monotonic()
            self.count += 1

    def get(self) -> M | None:
        """The newest message, or None before the first."""
        with self._lock:
            return self._value

    def age_s(self) -> float:
        """Seconds since the newest message arrived (inf before the first)."""
        with self._lock:
            return time.monotonic() - self._stamp if self._value is not None else float("inf")


class Channel(Generic[M]):
    """A subscription drained by the caller's thread instead of a callback on Zenoh's.

    Samples wait in a ring of ``capacity`` inside Zenoh (when it is full the oldest is dropped,
    uncounted: for observers that show the newest data, never for control), so no Python runs
    on Zenoh's threads and the drain decides when, and how much, to decode.
    """

    def __init__(self, handler: Any, msg_type: type[M], name: str, drops: DropCounter) -> None:
        self._handler = handler
        self._decode = msgspec.json.Decoder(msg_type).decode
        self.name = name
        self._drops = drops

    def payloads(self) -> list[bytes]:
        """Every payload waiting, oldest first (empty once the subscription is undeclared)."""
        out: list[bytes] = []
        try:
            sample = self._handler.try_recv()
            while sample is not None:
                out.append(sample.payload.to_bytes())
                sample = self._handler.try_recv()
        except zenoh.ZError:  # undeclared: the bus is closing
            pass
        return out

    def decode(self, payload: bytes) -> M | None:
        """The message in ``payload``, or None (counted in the bus's drops) if it is invalid."""
        if len(payload) > MAX_PAYLOAD_BYTES:
            self._drops.count(self.name, "too_large", f"{len(payload)} bytes")
            return None
        try:
            return self._decode(payload)
        except (msgspec.DecodeError, msgspec.ValidationError, ValueError) as err:
            self._drops.count(self.name, classify_decode_error(err), str(err))
            return None

    def drain(self) -> list[M]:
        """Every valid message waiting, oldest first."""
        return [m for m in map(self.decode, self.payloads()) if m is not None]


class Bus:
    """Typed access to one Zenoh session for one robot name."""

    def __init__(self, session: Any, robot: str) -> None:
        self.session = session
        self.robot = robot
        self.drops = DropCounter()
        self._keep: list[Any] = []  # declared entities, undeclared on close
        self._closed = False

    @classmethod
    @contextmanager
    def open(cls, cfg: ZenohConfig, robot: str) -> Iterator[Bus]:
        """Open a session from ``cfg`` and yield a Bus; the session is closed on exit."""
        bus = cls(cfg.open_session(), robot)
        try:
            yield bus
        finally:
            bus.close()

    def close(self) -> None:
        """Undeclare everything and close the session (idempotent)."""
        if self._closed:
            return
        self._closed = True
        for entity in reversed(self._keep):
            try:
                entity.undeclare()
            except Exception:  # the session may already be going down
                log.debug("undeclare failed", exc_info=True)
        self._keep.clear()
        try:
            self.session.close()
        except zenoh.ZError as err:  # Zenoh gives up on a link after its close timeout
            log.warning("Zenoh session close: %s", err)

    # -- publish ---------------------------------------------------------------------------

    def publisher(self, topic: Topic[M], **fields: str) -> Publisher[M]:
        """Declare a publisher on ``topic`` (BLOCK congestion control when reliable)."""
        key = topic.key(self.robot, **fields)
        cc = zenoh.CongestionControl.BLOCK if topic.reliable else zenoh.CongestionControl.DROP
        pub = self.session.declare_publisher(key, congestion_control=cc)
        self._keep.append(pub)
        return Publisher(pub, key)

    def state_publisher(self, every_ticks: int) -> StatePublisher:
        """The plant's state publisher: ``STATE`` every tick, ``STATE_MPC`` every
        ``every_ticks`` (``rates.control_per_mpc``)."""
        return StatePublisher(self.publisher(STATE), self.publisher(STATE_MPC), every_ticks)

    # -- subscribe -------------------------------------------------------------------------

    def _decoder(
        self,
        msg_type: type[M],
        name: str,
        callback: Callable[[M], None],
        lock: Any | None,
        admit: Callable[[], str] | None = None,
    ) -> Callable[[Any], None]:
        decode = msgspec.json.Decoder(msg_type).decode

        def on_sample(sample: Any) -> None:
            if admit is not None and (refusal := admit()):
                self.drops.count(name, "refused", refusal)
                return
            payload = sample.payload.to_bytes()
            if len(payload) > MAX_PAYLOAD_BYTES:
                self.drops.count(name, "too_large", f"{len(payload)} bytes")
                return
            try:
                msg = decode(payload)
            except (msgspec.DecodeError, msgspec.ValidationError, ValueError) as err:
                self.drops.count(name, classify_decode_error(err), str(err))
                return
            try:
                if lock is None:
                    callback(msg)
                else:
                    with lock:
                        callback(msg)
            except Exception as err:
                self.drops.count(name, "handler_error", repr(err))
                log.exception("handler for %s failed", name)

        return on_sample

    def subscribe(
        self,
        topic: Topic[M],
        callback: Callable[[M], None],
        *,
        lock: Any | None = None,
        key: str | None = None,
        admit: Callable[[], str] | None = None,
        **fields: str,
    ) -> None:
        """Call ``callback`` with each valid message on ``topic`` (or on the explicit ``key``).

        ``admit``, called first on Zenoh's thread without ``lock``, returns why every message
        is refused for now ("" to read it): refused unread, counted as ``refused``.
        """
        k = key if key is not None else topic.key(self.robot, **fields)
        handler = self._decoder(topic.msg_type, topic.name, callback, lock, admit)
        self._keep.append(self.session.declare_subscriber(k, handler))

    def subscribe_estop(
        self, callback: Callable[[EStop], None], *, lock: Any | None = None
    ) -> None:
        """Call ``callback`` with each e-stop engagement (``control/estop``) and release
        (``control/estop/release``); one whose ``engaged`` contradicts its key is dropped
        (``wrong_key``), so access control on the release key decides who may release."""
        for engaged in (True, False):
            topic = estop_topic(engaged)

            def checked(msg: EStop, engaged: bool = engaged, name: str = topic.name) -> None:
                if msg.engaged != engaged:
                    self.drops.count(name, "wrong_key", f"engaged={msg.engaged}")
                    return
                callback(msg)

            self.subscribe(topic, checked, lock=lock)

    def latest(self, topic: Topic[M], **fields: str) -> Latest[M]:
        """Subscribe and keep only the newest message."""
        holder: Latest[M] = Latest()
        # named, so that mypy knows ``fields`` (key fields) are neither of them
        self.subscribe(topic, holder.set, key=None, admit=None, **fields)
        return holder

    def channel(self, topic: Topic[M], capacity: int, **fields: str) -> Channel[M]:
        """Subscribe into a ring of ``capacity`` samples that the caller drains (:class:`Channel`)."""
        sub = self.session.declare_subscriber(
            topic.key(self.robot, **fields), zenoh.handlers.RingChannel(capacity)
        )
        self._keep.append(sub)
        return Channel(sub, topic.msg_type, topic.name, self.drops)

    def subscribe_raw(self, key_expr: str, callback: Callable[[str, bytes], None]) -> None:
        """Raw samples (key, payload bytes) on any key expression, e.g. for the recorder."""

        def on_sample(sample: Any) -> None:
            try:
                callback(str(sample.key_expr), sample.payload.to_bytes())
            except Exception as err:
                self.drops.count("raw", "handler_error", repr(err))
                log.exception("raw handler failed")

        self._keep.append(self.session.declare_subscriber(key_expr, on_sample))

    def put_raw(self, key: str, payload: bytes) -> None:
        """Publish raw bytes on ``key`` (replay); BLOCK so nothing is dropped."""
        self.session.put(key, payload, congestion_control=zenoh.CongestionControl.BLOCK)

    # -- query -----------------------------------------------------------------------------

    def serve(
        self, service: Service[M, R], handler: Callable[[M], R], *, lock: Any | None = None
    ) -> None:
        """Answer queries on ``service`` with ``handler(request)``; bad requests are counted."""
        key = service.key(self.robot)
        decode = msgspec.json.Decoder(service.request_type).decode
        encode = msgspec.json.encode
        name = service.template.removeprefix(f"{ROOT}/{{robot}}/")

        def on_query(query: Any) -> None:
            payload = query.payload
            raw = payload.to_bytes() if payload is not None else b""
            if len(raw) > MAX_PAYLOAD_BYTES:
                self.drops.count(name, "too_large", f"{len(raw)} bytes")
                query.reply_err(f"bad request: {len(raw)} bytes > {MAX_PAYLOAD_BYTES}".encode())
                return
            try:
                req = decode(raw)
            except (msgspec.DecodeError, msgspec.ValidationError, ValueError) as err:
                self.drops.count(name, classify_decode_error(err), str(err))
                query.reply_err(f"bad request: {str(err)[:200]}".encode())
                return
            try:
                if lock is None:
                    reply = handler(req)
                else:
                    with lock:
                        reply = handler(req)
            except Exception as err:
                self.drops.count(name, "handler_error", repr(err))
                log.exception("queryable %s failed", name)
                query.reply_err(f"handler failed: {err!r}".encode())
                return
            query.reply(key, encode(reply))

        self._keep.append(self.session.declare_queryable(key, on_query))

    def request(self, service: Service[M, R], req: M, timeout_s: float = 2.0) -> R:
        """Send ``req`` and return the first valid reply; raise TimeoutError or RuntimeError."""
        key = service.key(self.robot)
        replies = self.session.get(key, payload=msgspec.json.encode(req), timeout=timeout_s)
        decode = msgspec.json.Decoder(service.reply_type).decode
        errors: list[str] = []
        for reply in replies:
            if reply.ok is not None:
                return decode(reply.ok.payload.to_bytes())
            if reply.err is not None:
                errors.append(reply.err.payload.to_bytes().decode(errors="replace"))
        if errors:
            raise RuntimeError(f"{key}: {'; '.join(errors)}")
        raise TimeoutError(f"no answer on {key} within {timeout_s} s (is the plant running?)")

    # -- liveliness ------------------------------------------------------------------------

    def declare_alive(self, service: str) -> None:
        """Hold a liveliness token for ``service`` until the bus closes."""
        self._keep.append(
            self.session.liveliness().declare_token(liveliness_key(self.robot, service))
        )

    def alive_services(self, timeout_s: float = 1.0) -> set[str]:
        """Names of the services whose liveliness tokens are currently present."""
        prefix = liveliness_key(self.robot, "")
        names: set[str] = set()
        for reply in self.session.liveliness().get(prefix + "*", timeout=timeout_s):
            if reply.ok is not None:
                names.add(str(reply.ok.key_expr).removeprefix(prefix))
        return names

    def watch_alive(self, callback: Callable[[str, bool], None]) -> None:
        """Call ``callback(service, alive)`` on every liveliness change (current ones first)."""
        prefix = liveliness_key(self.robot, "")

        def on_sample(sample: Any) -> None:
            alive = sample.kind == zenoh.SampleKind.PUT
            callback(str(sample.key_expr).removeprefix(prefix), alive)

        sub = self.session.liveliness().declare_subscriber(prefix + "*", on_sample, history=True)
        self._keep.append(sub)

    def wait_alive(
        self,
        names: set[str] | frozenset[str],
        timeout_s: float,
        abort: Callable[[], bool] | None = None,
    ) -> set[str]:
        """Wait until every name holds a liveliness token; return the ones still missing.

        Watches liveliness and also queries it once a second (a watch's history can miss a
        token that appeared while the subscription was being declared). ``abort`` returning
        True ends the wait early (e.g. a child process died, or a stop was requested).
        """
        alive: set[str] = set()
        cond = threading.Condition()

        def on_change(service: str, up: bool) -> None:
            with cond:
                (alive.add if up else alive.discard)(service)
                cond.notify_all()

        self.watch_alive(on_change)
        deadline = time.monotonic() + timeout_s
        next_query = time.monotonic() + 1.0
        while True:
            with cond:
                missing = set(names) - alive
                if not missing:
                    return missing
                cond.wait(0.1)
            now = time.monotonic()
            if (abort is not None and abort()) or now >= deadline:
                with cond:
                    return set(names) - alive
            if now >= next_query:
                found = self.alive_services(1.0)
                with cond:
                    alive |= found & set(names)
                next_query = time.monotonic() + 1.0
