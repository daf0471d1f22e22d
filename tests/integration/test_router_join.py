"""A service that reaches no router says so, and why (real sessions on loopback)."""

from __future__ import annotations

import json
import logging
import threading
import time
from collections.abc import Iterator
from typing import Any

import pytest
import zenoh

from shared.config.zenoh_acl import stack_zid
from shared.launcher import free_port
from shared.router_watch import warn_without_router

pytestmark = pytest.mark.integration
WHY = "no router for this test's peer"


def _conf(mode: str, endpoint: str, zid: str = "") -> Any:
    conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps(mode))
    conf.insert_json5("scouting/multicast/enabled", "false")
    key = "listen/endpoints" if mode == "router" else "connect/endpoints"
    conf.insert_json5(key, json.dumps([endpoint]))
    if mode == "peer":
        conf.insert_json5("listen/endpoints", json.dumps(["tcp/127.0.0.1:0"]))
    if zid:
        conf.insert_json5("id", json.dumps(zid))
    return conf


@pytest.fixture
def router() -> Iterator[str]:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    session: Any = zenoh.open(_conf("router", endpoint))
    try:
        yield endpoint
    finally:
        session.close()


def _warned(endpoint: str, zid: str, caplog: pytest.LogCaptureFixture) -> bool:
    stop = threading.Event()
    session: Any = zenoh.open(_conf("peer", endpoint, zid))
    try:
        with caplog.at_level(logging.WARNING, logger="shared.router_watch"):
            warn_without_router(session, 0.5, WHY, stop)
            time.sleep(1.5)
    finally:
        stop.set()
        session.close()
    return WHY in caplog.text


def test_a_second_process_with_a_stack_processes_id_warns(
    router: str, caplog: pytest.LogCaptureFixture
) -> None:
    first: Any = zenoh.open(_conf("peer", router, stack_zid("dashboard")))
    try:
        assert _warned(router, stack_zid("dashboard"), caplog)  # the router refuses the id
    finally:
        first.close()


def test_a_process_that_joins_does_not_warn(router: str, caplog: pytest.LogCaptureFixture) -> None:
    assert not _warned(router, stack_zid("dashboard"), caplog)


def test_a_process_without_a_router_warns(caplog: pytest.LogCaptureFixture) -> None:
    assert _warned(f"tcp/127.0.0.1:{free_port()}", "", caplog)
