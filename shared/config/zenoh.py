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

    def to_zenoh(self) -> Any:
        """A ``zenoh.Config`` for a service process."""
        conf = zenoh.Config()
        conf.insert_json5("mode", json.dumps(self.mode))
        conf.insert_json5("connect/endpoints", json.dumps([self.router_endpoint]))
        if self.mode == "peer":
            conf.insert_json5("listen/endpoints", json.dumps(list(self.listen)))
        conf.insert_json5("scouting/multicast/enabled", "false")
        return conf
