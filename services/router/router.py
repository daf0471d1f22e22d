"""Run a Zenoh router from ``configs/zenoh/router.json5`` on the stack's router endpoint."""

from __future__ import annotations

import argparse
import json
import logging
import signal
import threading
from typing import Any

import zenoh

from shared.args import add_config_args, load_from_args, setup_logging
from shared.config import ConfigError, StackConfig
from shared.parent import watch_parent
from shared.topics import liveliness_key

log = logging.getLogger("router")


def router_config(cfg: StackConfig) -> Any:
    """The router's zenoh.Config: the json5 file, with ``listen`` from ``zenoh.router_endpoint``."""
    conf = zenoh.Config.from_file(str(cfg.path(cfg.zenoh.router_config)))
    conf.insert_json5("mode", '"router"')
    conf.insert_json5("listen/endpoints", json.dumps([cfg.zenoh.router_endpoint]))
    cfg.zenoh.apply_transport(conf)
    return conf


def main(argv: list[str] | None = None) -> int:
    """Open the router session, hold a liveliness token, run until SIGINT/SIGTERM."""
    parser = argparse.ArgumentParser(prog="thrustwalk-router")
    add_config_args(parser)
    args = parser.parse_args(argv)
    setup_logging(args.log_level, "router")
    try:
        cfg = load_from_args(args)
    except ConfigError as err:
        log.error("%s", err)
        return 2
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    watch_parent(stop)
    session = zenoh.open(router_config(cfg))
    try:
        token = session.liveliness().declare_token(liveliness_key(cfg.robot, "router"))
        log.info("listening on %s", cfg.zenoh.router_endpoint)
        stop.wait()
        token.undeclare()  # type: ignore[no-untyped-call]
    finally:
        session.close()  # type: ignore[no-untyped-call]
    log.info("stopped")
    return 0
