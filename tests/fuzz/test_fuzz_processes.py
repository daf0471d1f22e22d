"""The fuzzer against real processes: sim, gait, mpc and crd on the wall clock on a real
router, every topic and queryable sent the same families of payloads (tests.fuzz.fuzzer) as
raw Zenoh puts and queries. Afterwards every process is still alive and publishing Health,
none counted a ``handler_error``, and the plant counted the malformed input it dropped."""

from __future__ import annotations

import time
from collections import Counter
from typing import Any

import msgspec
import pytest
from hypothesis import HealthCheck, given, settings

from shared.bus import Bus
from shared.config.zenoh import ZenohConfig
from shared.launcher import ProcessGroup, wait_until
from shared.messages import Health
from shared.topics import ROOT
from tests.fuzz.fuzzer import Case, keys, payloads

pytestmark = pytest.mark.integration
SERVICES = ("sim", "gait", "mpc", "crd")
PER_KEY = 25


def _send(bus: Bus, case: Case, tried: Counter[str]) -> None:
    @settings(
        max_examples=PER_KEY,
        database=None,
        deadline=None,
        derandomize=True,
        suppress_health_check=list(HealthCheck),
    )
    @given(payloads(case.msg_type))
    def one(drawn: tuple[str, bytes]) -> None:
        _, payload = drawn
        tried[case.msg_type.__name__] += 1
        if case.query:
            for _reply in bus.session.get(case.key, payload=payload, timeout=1.0):
                pass
        else:
            bus.put_raw(case.key, payload)

    one()


def test_fuzzed_payloads_on_every_key_crash_no_process(router_endpoint: str) -> None:
    robot = "fuzzproc"
    argv = ["--set", f"zenoh.router_endpoint={router_endpoint}", "--set", f"robot={robot}"]
    argv += ["--set", "lockstep.enabled=false", "--set", "mpc.mode=crd"]
    argv += ["--set", "sim.settle_s=0.2", "--set", "services=[gait,mpc,crd]"]
    group = ProcessGroup(out=None)
    children = {name: group.start_service(name, argv) for name in SERVICES}
    health: dict[str, Health] = {}
    decode = msgspec.json.Decoder(Health).decode

    def on_health(_key: str, payload: bytes) -> None:
        h = decode(payload)
        health[h.service] = h

    try:
        with Bus.open(ZenohConfig(router_endpoint=router_endpoint), robot) as bus:
            assert wait_until(lambda: set(SERVICES) <= bus.alive_services(0.3), 90.0), {
                n: "\n".join(c.tail) for n, c in children.items()
            }
            tried: Counter[str] = Counter()
            for case in keys(robot):
                _send(bus, case, tried)
            bus.subscribe_raw(f"{ROOT}/{robot}/health/*", on_health)
            time.sleep(1.5)  # the processes take what is queued; two Health reports
            started = time.monotonic()
            assert wait_until(lambda: set(SERVICES) <= set(health), 10.0), sorted(health)
            health.clear()
            assert wait_until(lambda: set(SERVICES) <= set(health), 10.0), sorted(health)
            waited = time.monotonic() - started
        dead = {n: "\n".join(c.tail) for n, c in children.items() if c.proc.poll() is not None}
        assert not dead, dead
        errors: dict[str, Any] = {
            n: {k: v for k, v in h.drops.items() if "handler_error" in k} for n, h in health.items()
        }
        assert all(not e for e in errors.values()), errors
        sim_drops = health["sim"].drops
        assert sum(sim_drops.values()) > 0, sim_drops
        for kind in ("decode", "too_large"):
            assert any(k.endswith(kind) for k in sim_drops), (kind, sim_drops)
        assert sum(tried.values()) == PER_KEY * len(keys(robot)), tried
        print({"tried": dict(tried), "sim_drops": sim_drops, "health_wait_s": round(waited, 2)})
    finally:
        group.stop()
