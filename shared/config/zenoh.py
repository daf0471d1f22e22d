"""How a process joins the Zenoh network: one place for mode, endpoints and scouting."""

from __future__ import annotations

import json
from typing import Any, Literal

import zenoh

from shared.config.base import Config


class ZenohConfig(Config, frozen=True, kw_only=True):
    """Transport settings shared by every service (and by the router it connects to).

    Services are peers that connect to the router's endpoint and listen on an ephemeral
    loopback port, so after discovery through the router they talk to each other directly.
    Multicast scouting is off: every endpoint is explicit.
    """

    router_endpoint: str = "tcp/127.0.0.1:7447"
    mode: Literal["peer", "client"] = "peer"
    listen: tuple[str, ...] = ("tcp/127.0.0.1:0",)
    router_config: str = "zenoh/router.json5"  # relative to the configs directory
    # Zenoh's low-latency unicast transport (no batching thread, QoS off). Off by default: with
    # peers it loses routes (zenoh 1.10.2: one peer's liveliness token never reached another in
    # 3 of 5 loopback trials through a router, see docs/architecture.md "Transport"), and here
    # peer + default transport measured 377-457 us RTT p50 against 586-669 us for client +
    # lowlatency.
    # Only allowed in client mode, where every hop is a client-router link. Every process of one
    # network must agree, the router included.
    lowlatency: bool = False

    def __post_init__(self) -> None:
        if self.lowlatency and self.mode == "peer":
            raise ValueError(
                "zenoh.lowlatency needs zenoh.mode=client: with peers the low-latency transport "
                "loses peer-to-peer routes (zenoh 1.10.2)"
            )

    def apply_transport(self, conf: Any) -> None:
        """Set the transport options every process (router included) must share."""
        conf.insert_json5("scouting/multicast/enabled", "false")
        if self.lowlatency:
            conf.insert_json5("transport/unicast/lowlatency", "true")
            conf.insert_json5("transport/unicast/qos/enabled", "false")

    def to_zenoh(self) -> Any:
        """A ``zenoh.Config`` for a service process."""
        conf = zenoh.Config()
        conf.insert_json5("mode", json.dumps(self.mode))
        conf.insert_json5("connect/endpoints", json.dumps([self.router_endpoint]))
        if self.mode == "peer":
            conf.insert_json5("listen/endpoints", json.dumps(list(self.listen)))
        self.apply_transport(conf)
        return conf
