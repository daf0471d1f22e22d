"""A hypothesis fuzzer for every topic of ``shared.topics`` against the services' decode and
handler paths, in process (``tests.fuzz.harness``: the real Bus callbacks on a recorded
session, the real shells and cores of sim, gait, mpc and crd).

Each example is one payload for one key, drawn from five families:

* ``bytes``: random bytes;
* ``json``: random JSON values (NaN / Infinity tokens included), of any type;
* ``mutant``: a valid message with one field replaced by a hostile token (NaN, ±1e999, null,
  a 100 kB string, a 100 000-element array, a 400-digit integer, a wrong type), removed, or
  its array one element short or long, or an unknown field added;
* ``boundary``: a valid message whose numbers are redrawn from boundary values (±1e308, 0,
  -0.0, 5e-324, huge ticks, ...) and random finite floats: these pass decoding and reach the
  handlers and the cores;
* ``valid``: a valid message, to keep the services in states where the others matter.

After each example the sim steps one tick. A crash is an exception out of a bus callback or
a step, a ``handler_error`` drop (a handler raised on a message the bus had validated), or a
published message its own topic's decoder refuses (e.g. a NaN turned into ``null``).

``python -m tests.fuzz.fuzzer --examples N`` runs a campaign of N examples per key and prints
the counts per message type as JSON; the default test run keeps N small.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import Counter
from dataclasses import dataclass, field
from typing import Any

import msgspec
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from shared.bus import Channel, DropCounter
from shared.config import StackConfig, load_stack
from shared.messages import ArmRequest, Msg
from shared.runtime import ServiceBase
from shared.topics import ALL_TOPICS, ARM, HEALTH, PUSH_REQUEST, RESET, topic_for_key
from tests.fuzz.harness import FakeSession, build
from tests.samples import samples

HOSTILE = [
    "NaN", "Infinity", "-Infinity", "1e999", "-1e999", "null", "9" * 400, "-0.0",
    "1.7976931348623157e308", "5e-324", '"' + "x" * 100_000 + '"',
    "[" + ",".join(["1.0"] * 100_000) + "]", "{}", "[]", "true", '"s"', "-1", "18446744073709551616",
]  # fmt: skip
BOUNDARY_FLOATS = [0.0, -0.0, 5e-324, 1e-300, 1e308, -1e308, 1.0, -1.0, 1e6, -1e6, 3.14159]
BOUNDARY_INTS = [0, 1, -1, 2**31, 2**53, 2**63 - 1, 2**64, -(2**63)]
SIM_CFG = ["lockstep.enabled=false", "sim.settle_s=0", "mpc.mode=crd"]


def _json(value: Any) -> str:
    return json.dumps(value, allow_nan=True)


def _hostile_field(sample: dict[str, Any], data: st.DataObject) -> str:
    """The sample's JSON with one field hostile, missing, resized or an extra one."""
    name = data.draw(st.sampled_from(sorted(sample)))
    how = data.draw(st.sampled_from(["token", "drop", "short", "long", "element", "extra"]))
    parts = {k: _json(v) for k, v in sample.items()}
    value = sample[name]
    if how == "drop":
        del parts[name]
    elif how == "extra":
        parts[data.draw(st.text(max_size=20))] = data.draw(st.sampled_from(HOSTILE))
    elif how in ("short", "long", "element") and isinstance(value, list) and value:
        if how == "short":
            parts[name] = _json(value[:-1])
        elif how == "long":
            parts[name] = _json([*value, value[-1]])
        else:
            i = data.draw(st.integers(0, len(value) - 1))
            items = [_json(v) for v in value]
            items[i] = data.draw(st.sampled_from(HOSTILE))
            parts[name] = "[" + ",".join(items) + "]"
    else:
        parts[name] = data.draw(st.sampled_from(HOSTILE))
    return "{" + ",".join(f"{json.dumps(k)}:{v}" for k, v in parts.items()) + "}"


def _boundary(value: Any, data: st.DataObject) -> Any:
    """``value`` with its numbers redrawn from boundary values and finite floats."""
    if isinstance(value, bool):
        return data.draw(st.booleans())
    if isinstance(value, float):
        return data.draw(
            st.one_of(
                st.sampled_from(BOUNDARY_FLOATS), st.floats(allow_nan=False, allow_infinity=False)
            )
        )
    if isinstance(value, int):
        return data.draw(st.one_of(st.sampled_from(BOUNDARY_INTS), st.integers(-10, 10**6)))
    if isinstance(value, list):
        return [_boundary(v, data) for v in value]
    if isinstance(value, dict):
        return {k: _boundary(v, data) for k, v in value.items()}
    if isinstance(value, str):
        return data.draw(st.one_of(st.just(value), st.text(max_size=200)))
    return value


JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.floats() | st.integers() | st.text(max_size=40),
    lambda c: st.lists(c, max_size=8) | st.dictionaries(st.text(max_size=10), c, max_size=8),
    max_leaves=30,
)


def payloads(msg_type: type[Msg]) -> st.SearchStrategy[tuple[str, bytes]]:
    """(family, payload) for ``msg_type``."""
    extra: dict[type[Msg], Msg] = {ArmRequest: ArmRequest(arm=False, reason="fuzz")}
    base = msgspec.to_builtins((samples() | extra)[msg_type])

    @st.composite
    def draw(data: st.DrawFn) -> tuple[str, bytes]:
        family = data(st.sampled_from(["bytes", "json", "mutant", "boundary", "valid"]))
        if family == "bytes":
            return family, data(st.binary(max_size=512))
        if family == "json":
            return family, _json(data(JSON_VALUES)).encode()
        inner = data(st.data())
        if family == "mutant":
            return family, _hostile_field(base, inner).encode()
        if family == "boundary":
            return family, _json(_boundary(base, inner)).encode()
        return family, _json(base).encode()

    return draw()


@dataclass
class Target:
    """Everything built for one campaign: the services and their sessions."""

    cfg: StackConfig
    services: dict[str, tuple[ServiceBase, FakeSession, Any]]
    drops: DropCounter = field(default_factory=DropCounter)

    def close(self) -> None:
        for service, _, _ in self.services.values():
            service.close()


def build_targets() -> Target:
    """sim, gait, mpc and crd in process (realtime: each answers what it is given)."""
    from services.crd.service import CrdService  # noqa: PLC0415
    from services.gait.service import GaitService  # noqa: PLC0415
    from services.mpc.service import MpcService  # noqa: PLC0415
    from services.sim.service import SimService  # noqa: PLC0415

    cfg = load_stack(SIM_CFG)
    built = {}
    for name, cls in (
        ("sim", SimService),
        ("gait", GaitService),
        ("mpc", MpcService),
        ("crd", CrdService),
    ):
        svc, session, ctx = build(name, cfg, cls)
        session.keep_published = True
        built[name] = (svc, session, ctx)
    return Target(cfg, built)


@dataclass(frozen=True)
class Case:
    """One key the fuzzer sends to, the message type it carries, and whether it is queried."""

    key: str
    msg_type: type[Msg]
    query: bool = False


def keys(robot: str) -> list[Case]:
    """Every key the fuzzer sends to: the topics (health as the sim's) and the queryables."""
    out = [
        Case(t.key(robot, service="sim") if t is HEALTH else t.key(robot), t.msg_type)
        for t in ALL_TOPICS
    ]
    out += [Case(s.key(robot), s.request_type, True) for s in (PUSH_REQUEST, RESET, ARM)]
    return out


@dataclass
class Tally:
    """Examples per message type and family, the handlers reached, and crashes."""

    tried: Counter[str] = field(default_factory=Counter)
    families: Counter[str] = field(default_factory=Counter)
    delivered: Counter[str] = field(default_factory=Counter)
    crashes: list[str] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        return {
            "tried_per_type": dict(self.tried),
            "families": dict(self.families),
            "handler_calls_per_type": dict(self.delivered),
            "total": sum(self.tried.values()),
            "crashes": len(self.crashes),
            "crash_examples": self.crashes[:5],
        }


def _check_outputs(session: FakeSession, tally: Tally, where: str) -> None:
    for key, payload in session.published:
        topic = topic_for_key(key)
        if topic is None:
            continue
        try:
            msgspec.json.decode(payload, type=topic.msg_type)
        except (msgspec.DecodeError, msgspec.ValidationError) as err:
            tally.crashes.append(f"{where}: published an invalid {topic.name}: {err}")
    session.published.clear()


def run_one(target: Target, case: Case, payload: bytes, tally: Tally) -> None:
    """Deliver one payload to every in-process subscriber (or queryable) of its key, step."""
    key, msg_type, query = case.key, case.msg_type, case.query
    name = msg_type.__name__
    tally.tried[name] += 1
    reached = 0
    for svc_name, (_, session, _) in target.services.items():
        try:
            reached += len(session.query(key, payload)) if query else session.deliver(key, payload)
        except Exception as err:
            tally.crashes.append(f"{svc_name} {name}: {err!r}")
    if not reached:  # nobody here subscribes (dashboard, status, hardware): the decode path
        Channel(None, msg_type, key, target.drops).decode(payload)
    tally.delivered[name] += reached
    sim, _, ctx = target.services["sim"]
    try:
        with ctx.lock:
            sim._step()  # type: ignore[attr-defined]
    except Exception as err:
        tally.crashes.append(f"sim step after {name}: {err!r}")
        sim._on_reset(msgspec.json.decode(b"{}", type=RESET.request_type))  # type: ignore[attr-defined]
    for svc_name, (_, session, sctx) in target.services.items():
        _check_outputs(session, tally, svc_name)
        errors = {k: v for k, v in sctx.bus.drops.snapshot().items() if k.endswith("handler_error")}
        if errors:
            tally.crashes.append(f"{svc_name} {name}: {errors}")
            sctx.bus.drops._counts = {  # counted once
                k: v for k, v in sctx.bus.drops._counts.items() if not k.endswith("handler_error")
            }


def _fuzz_key(target: Target, tally: Tally, case: Case, *, examples: int, seed: int | None) -> Any:
    @settings(
        max_examples=examples,
        database=None,
        deadline=None,
        derandomize=seed is not None,
        suppress_health_check=list(HealthCheck),
    )
    @given(payloads(case.msg_type))
    def one(drawn: tuple[str, bytes]) -> None:
        family, payload = drawn
        tally.families[family] += 1
        run_one(target, case, payload, tally)

    return one


def campaign(examples: int, *, seed: int | None = 0) -> Tally:
    """``examples`` payloads per key (hypothesis, derandomised by ``seed``); the tally."""
    target = build_targets()
    tally = Tally()
    try:
        for case in keys(target.cfg.robot):
            _fuzz_key(target, tally, case, examples=examples, seed=seed)()
    finally:
        target.close()
    return tally


def main(argv: list[str] | None = None) -> int:
    """The CLI: a campaign of ``--examples`` per key, counts as JSON; exit 1 on a crash."""
    ap = argparse.ArgumentParser(prog="python -m tests.fuzz.fuzzer")
    ap.add_argument("--examples", type=int, default=500, help="payloads per key")
    ap.add_argument("--random", action="store_true", help="random draws (default: derandomised)")
    args = ap.parse_args(argv)
    t0 = time.monotonic()
    tally = campaign(args.examples, seed=None if args.random else 0)
    out = tally.as_dict() | {
        "examples_per_key": args.examples,
        "wall_s": round(time.monotonic() - t0, 1),
    }
    print(json.dumps(out, indent=1))
    return 1 if tally.crashes else 0


if __name__ == "__main__":
    sys.exit(main())
