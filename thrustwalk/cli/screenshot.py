"""``thrustwalk screenshot``: the README's picture of the dashboard, taken by a real browser.

Starts a private stack on the wall clock (router, sim, gait, crd, mpc, dashboard on free
loopback ports, under its own robot name, no recorder), lets the robot trot, opens the dashboard
in headless Chromium, presses Push once so the arrow and the response are in the picture, and
writes a PNG. Everything it started is stopped before it returns.
"""

from __future__ import annotations

import argparse
import logging
import time
from pathlib import Path

from shared.args import add_config_args, config_args, load_from_args, setup_logging
from shared.bus import Bus
from shared.config import ConfigError
from shared.launcher import ProcessGroup, free_port
from thrustwalk.browser import CHROMIUM, CHROMIUM_ARGS, require_chromium
from thrustwalk.cli.up import start_stack

log = logging.getLogger("screenshot")
PAGE_TIMEOUT_MS = 180_000
VIEWPORT_W, VIEWPORT_H = 1280, 800


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Config arguments, the output file and how long the robot trots before the picture."""
    add_config_args(parser)
    parser.add_argument("--out", type=Path, default=Path("docs/dashboard.png"), help="PNG file")
    parser.add_argument(
        "--settle-s", type=float, default=8.0, help="wall seconds of trotting before the push"
    )
    parser.add_argument(
        "--after-push-s", type=float, default=1.0, help="wall seconds from the push to the picture"
    )


def _overrides(args: argparse.Namespace) -> list[str]:
    """A private realtime stack: free ports, its own robot name, trot, no recorder."""
    return [
        "lockstep.enabled=false",
        "scenario=scenarios/trot.yaml",
        "scenario.duration_s=100000",
        "mpc.mode=crd",
        "services=[gait, crd, mpc, dashboard]",
        f"zenoh.router_endpoint=tcp/127.0.0.1:{free_port()}",
        f"dashboard.port={free_port()}",
        "robot=screenshot",
        *args.overrides,
    ]


def run(args: argparse.Namespace) -> int:
    """Bring the stack up, take the picture, stop everything."""
    setup_logging(args.log_level, "screenshot")
    try:
        require_chromium()
    except FileNotFoundError as err:
        log.error("%s", err)
        return 2
    args.overrides = _overrides(args)
    try:
        cfg = load_from_args(args)
    except ConfigError as err:
        log.error("%s", err)
        return 2
    from playwright.sync_api import sync_playwright  # noqa: PLC0415 (only this command needs it)

    group = ProcessGroup(out=None)
    try:
        start_stack(group, cfg, config_args(args))
        with Bus.open(cfg.zenoh, cfg.robot) as bus:
            missing = bus.wait_alive(set(cfg.processes), 180.0, abort=lambda: bool(group.exited()))
            if missing or group.exited():
                log.error("stack not up: missing %s, exited %s", missing, group.exited())
                return 1
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
            try:
                page = browser.new_page(viewport={"width": VIEWPORT_W, "height": VIEWPORT_H})
                page.set_default_timeout(PAGE_TIMEOUT_MS)
                page.goto(f"http://127.0.0.1:{cfg.dashboard.port}")
                push = page.get_by_role("button", name="Push")
                push.wait_for()
                for close in page.locator(".mantine-Notification-closeButton").all():
                    close.click(force=True)  # viser's "software WebGL" toast covers the page
                time.sleep(args.settle_s)
                push.click()
                time.sleep(args.after_push_s)
                args.out.parent.mkdir(parents=True, exist_ok=True)
                page.screenshot(path=str(args.out))
            finally:
                browser.close()
    finally:
        group.stop()
    print(f"screenshot: {args.out}")
    return 0
