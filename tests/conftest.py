"""Fixtures shared by the integration tests: a private Zenoh router per test module."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from shared.config.zenoh import ZenohConfig
from shared.launcher import ProcessGroup, free_port, wait_for_tcp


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
