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
    # Zenoh's low-latency unicast transport (no batching thread; QoS off, which it needs). It
    # holds one link per pair of nodes and is negotiated per link (a link to a node without it
    # is a default one), so every process of one network should agree, the router included.
    # On: lower round trip and fewer missed ticks in the measured stack (docs/architecture.md
    # "Transport").
    lowlatency: bool = True
    # Which of two peers that learn of each other through the router's gossip dials the other:
    # "always" (Zenoh's default: both, possibly at once) or "greater-zid" (only the one with the
    # greater Zenoh id). With lowlatency, two simultaneous dials make each side refuse the
    # second link and both links close: the route is lost (docs/architecture.md "Transport",
    # ``python -m thrustwalk.benchmarks.peer_routes``), so lowlatency peers need "greater-zid".
    peer_autoconnect: Literal["always", "greater-zid"] = "greater-zid"

    def __post_init__(self) -> None:
        if self.lowlatency and self.mode == "peer" and self.peer_autoconnect != "greater-zid":
            raise ValueError(
                "zenoh.lowlatency with zenoh.mode=peer needs zenoh.peer_autoconnect=greater-zid: "
                "peers that dial each other at once lose their route (zenoh 1.10.2)"
            )

    def apply_transport(self, conf: Any) -> None:
        """Set the transport options every process (router included) must share."""
        conf.insert_json5("scouting/multicast/enabled", "false")
        if self.lowlatency:
            conf.insert_json5("transport/unicast/lowlatency", "true")
            conf.insert_json5("transport/unicast/qos/enabled", "false")
        if self.peer_autoconnect != "always":
            strategy = {"peer": {"to_router": "always", "to_peer": self.peer_autoconnect}}
            conf.insert_json5("scouting/gossip/autoconnect_strategy", json.dumps(strategy))

    def to_zenoh(self) -> Any:
        """A ``zenoh.Config`` for a service process."""
        conf = zenoh.Config()
        conf.insert_json5("mode", json.dumps(self.mode))
        conf.insert_json5("connect/endpoints", json.dumps([self.router_endpoint]))
        if self.mode == "peer":
            conf.insert_json5("listen/endpoints", json.dumps(list(self.listen)))
        self.apply_transport(conf)
        return conf
