"""A dashboard served beyond loopback without page authentication is a page to watch only.

``dashboard.host=0.0.0.0`` (every interface) with ``dashboard.controls`` at its default
(``auto``): the page, opened in a real headless Chromium, says it is watch-only and has no
controls but an E-STOP that engages (no Push, no Reset, no release); the process logs why.
``dashboard.controls=on`` brings them back.
"""

from __future__ import annotations

from functools import partial

import pytest
from playwright.sync_api import sync_playwright

from shared.bus import Bus
from shared.config.zenoh import ZenohConfig
from shared.launcher import ProcessGroup, free_port, wait_for_tcp, wait_until
from shared.messages import EStop
from tests.e2e.conftest import PAGE_TIMEOUT_MS
from thrustwalk.browser import CHROMIUM, CHROMIUM_ARGS

pytestmark = pytest.mark.e2e
ROBOT = "watchonly"


def _at_least(sent: list[EStop], n: int) -> bool:
    return len(sent) >= n


def _page_text(controls: str) -> tuple[str, bool, list[str], list[EStop]]:
    """(the page's text, a Push button there, the dashboard's output, the e-stops it sent
    after the first E-STOP click and again after a second) with ``controls``."""
    endpoint, port = f"tcp/127.0.0.1:{free_port()}", free_port()
    sets = [f"zenoh.router_endpoint={endpoint}", f"robot={ROBOT}", "lockstep.enabled=false"]
    sets += ["dashboard.host=0.0.0.0", f"dashboard.port={port}", f"dashboard.controls={controls}"]
    argv = [a for s in sets for a in ("--set", s)]
    group = ProcessGroup(out=None)
    try:
        group.start_service("router", argv)
        wait_for_tcp(endpoint, 30.0)
        dash = group.start_service("dashboard", argv)
        with (
            Bus.open(ZenohConfig(router_endpoint=endpoint), ROBOT) as bus,
            sync_playwright() as pw,
        ):
            assert not bus.wait_alive({"dashboard"}, 120.0, abort=lambda: bool(group.exited()))
            sent: list[EStop] = []
            bus.subscribe_estop(sent.append)
            browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
            try:
                page = browser.new_page()
                page.set_default_timeout(PAGE_TIMEOUT_MS)
                page.goto(f"http://127.0.0.1:{port}")
                page.get_by_text("camera follows the robot").wait_for()
                text = page.inner_text("body")
                push = page.get_by_role("button", name="Push").count() > 0
                for clicks in (1, 2):
                    page.get_by_role("button", name="E-STOP").first.click()
                    assert wait_until(partial(_at_least, sent, clicks), 10.0), sent
                return text, push, list(dash.tail), list(sent)
            finally:
                browser.close()
    finally:
        group.stop()


def test_beyond_loopback_the_page_only_engages_the_estop_unless_controls_are_on() -> None:
    text, push, out, sent = _page_text("auto")
    assert "Watch only" in text and not push and "Reset" not in text
    assert any("controls off: served on 0.0.0.0" in line for line in out), out
    assert [m.engaged for m in sent] == [True, True]  # a second press does not release
    text, push, _, sent = _page_text("on")
    assert push and "Watch only" not in text
    assert [m.engaged for m in sent] == [True, False]  # with controls, E-STOP toggles
