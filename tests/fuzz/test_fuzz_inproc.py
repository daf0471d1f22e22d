"""The in-process fuzz campaign (tests.fuzz.fuzzer): every topic and queryable, malformed and
boundary payloads through the bus's decode and each service's handler; no crash.

The default run keeps it to a few examples per key (~3 s); ``FUZZ_EXAMPLES=2000 pytest -m slow
tests/fuzz`` (or ``python -m tests.fuzz.fuzzer --examples N``) runs a campaign."""

from __future__ import annotations

import os

import msgspec
import pytest

from shared.messages import EStop
from shared.topics import CONTROL_ESTOP
from tests.fuzz.fuzzer import Case, Tally, build_targets, campaign, keys, run_one

QUICK = 8


def test_quick_campaign_has_no_crash() -> None:
    tally = campaign(QUICK)
    assert tally.crashes == []
    robot_keys = keys("husky")
    assert sum(tally.tried.values()) == QUICK * len(robot_keys)
    assert set(tally.tried) == {c.msg_type.__name__ for c in robot_keys}


def test_a_raising_handler_is_counted_as_a_crash() -> None:
    target = build_targets()
    try:
        sim = target.services["sim"][0]

        def boom(_msg: EStop) -> None:
            raise RuntimeError("boom")

        sim.inbox.on_estop = boom  # type: ignore[attr-defined]
        tally = Tally()
        key = CONTROL_ESTOP.key(target.cfg.robot)
        run_one(target, Case(key, EStop), msgspec.json.encode(EStop(engaged=True)), tally)
    finally:
        target.close()
    assert len(tally.crashes) == 1 and "handler_error" in tally.crashes[0]


@pytest.mark.slow
@pytest.mark.skipif("FUZZ_EXAMPLES" not in os.environ, reason="a campaign: set FUZZ_EXAMPLES")
def test_campaign() -> None:
    examples = int(os.environ["FUZZ_EXAMPLES"])
    tally = campaign(examples)
    print(tally.as_dict())
    assert tally.crashes == []
