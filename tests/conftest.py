"""Fixtures shared by the integration tests: a private Zenoh router per test module.

Also the hypothesis profile: under CI (``CI`` set, as .ci/run's runner sets it) the property
tests draw the same examples every run, so a gate does not fail on a counterexample that a
random draw happens to find that day (a Dynamixel SDK unstuffing bug was found that way, in
a developer's run). Developers' runs stay random and keep finding new ones.
"""

from __future__ import annotations

import os
from collections.abc import Iterator

import pytest
from hypothesis import settings

from shared.config.zenoh import ZenohConfig
from shared.launcher import ProcessGroup, free_port, wait_for_tcp

settings.register_profile("ci", derandomize=True)
if os.environ.get("CI"):
    settings.load_profile("ci")


@pytest.fixture(scope="module")
def router_endpoint() -> Iterator[str]:
    """A real router process on a free loopback port; stopped after the module."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    group = ProcessGroup(out=None)
    group.start_service("router", ["--set", f"zenoh.router_endpoint={endpoint}"])
    try:
        wait_for_tcp(endpoint, 30.0)
        yield endpoint
    finally:
        group.stop()


@pytest.fixture
def zenoh_cfg(router_endpoint: str) -> ZenohConfig:
    """Bus settings that join the module's router."""
    return ZenohConfig(router_endpoint=router_endpoint)
