"""Run a Zenoh router from ``configs/zenoh/router.json5`` on the stack's router endpoint.

With ``zenoh.auth`` (the default) the router authenticates every link against the credentials
file and enforces each role's rights (shared.config.zenoh_acl.router_acl): it is where a
client that is not allowed to command the robot is refused.
"""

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
from shared.config.zenoh import private_dictionary
from shared.config.zenoh_acl import router_acl
from shared.config.zenoh_auth import CredentialsError
from shared.parent import watch_parent
from shared.topics import liveliness_key

log = logging.getLogger("router")


def router_config(cfg: StackConfig, dictionary_file: str | None = None) -> Any:
    """The router's zenoh.Config: the json5 file, with ``listen`` from ``zenoh.router_endpoint``;
    with ``zenoh.auth``, ``dictionary_file`` holds the users it accepts and the access rules
    come from their roles."""
    conf = zenoh.Config.from_file(str(cfg.path(cfg.zenoh.router_config)))
    conf.insert_json5("mode", '"router"')
    conf.insert_json5("listen/endpoints", json.dumps([cfg.zenoh.router_endpoint]))
    cfg.zenoh.apply_transport(conf)
    if cfg.zenoh.auth:
        if dictionary_file is None:
            raise ValueError("a router with zenoh.auth needs its usrpwd dictionary file")
        conf.insert_json5("transport/auth/usrpwd", json.dumps({"dictionary_file": dictionary_file}))
        conf.insert_json5("access_control", json.dumps(router_acl(cfg.zenoh.load_credentials())))
    return conf


def open_router(cfg: StackConfig) -> zenoh.Session:
    """Open the router's session (authenticating and enforcing the rules with ``zenoh.auth``)."""
    if not cfg.zenoh.auth:
        return zenoh.open(router_config(cfg))
    with private_dictionary(cfg.zenoh.load_credentials()) as path:
        return zenoh.open(router_config(cfg, path))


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
    try:
        session = open_router(cfg)
    except CredentialsError as err:
        log.error("%s", err)
        return 2
    try:
        token = session.liveliness().declare_token(liveliness_key(cfg.robot, "router"))
        log.info(
            "listening on %s (%s)",
            cfg.zenoh.router_endpoint,
            "authentication and access control on" if cfg.zenoh.auth else "open to anyone",
        )
        stop.wait()
        token.undeclare()  # type: ignore[no-untyped-call]
    finally:
        session.close()  # type: ignore[no-untyped-call]
    log.info("stopped")
    return 0
