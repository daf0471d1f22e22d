"""The transport settings: peer mode with Zenoh's low-latency transport is refused."""

from __future__ import annotations

import pytest

from shared.config.zenoh import ZenohConfig


def test_lowlatency_is_refused_for_peers() -> None:
    with pytest.raises(ValueError, match=r"lowlatency needs zenoh\.mode=client"):
        ZenohConfig(mode="peer", lowlatency=True)


def test_lowlatency_is_allowed_for_clients() -> None:
    assert ZenohConfig(mode="client", lowlatency=True).lowlatency
