"""When the dashboard's page offers its controls: loopback only, unless turned on or off."""

from __future__ import annotations

import msgspec
import msgspec.yaml
import pytest

from shared.config.dashboard import DashboardConfig, controls_shown, is_loopback


@pytest.mark.parametrize(
    ("host", "loopback"),
    [
        ("127.0.0.1", True),
        ("127.1.2.3", True),
        ("::1", True),
        ("localhost", True),
        ("0.0.0.0", False),
        ("192.168.1.20", False),
        ("::", False),
        ("robot.lab", False),
    ],
)
def test_loopback_hosts(host: str, loopback: bool) -> None:
    assert is_loopback(host) is loopback


def test_auto_follows_the_host_and_on_off_override_it() -> None:
    assert controls_shown(DashboardConfig())
    assert not controls_shown(DashboardConfig(host="0.0.0.0"))
    assert controls_shown(DashboardConfig(host="0.0.0.0", controls=True))
    assert not controls_shown(DashboardConfig(controls=False))


@pytest.mark.parametrize(("text", "shown"), [("on", True), ("true", True), ("off", False)])
def test_yaml_on_and_off_are_the_booleans(text: str, shown: bool) -> None:
    cfg = msgspec.yaml.decode(f"host: 0.0.0.0\ncontrols: {text}", type=DashboardConfig)
    assert controls_shown(cfg) is shown


def test_other_words_are_refused() -> None:
    with pytest.raises(msgspec.ValidationError, match="controls"):
        msgspec.convert({"controls": "maybe"}, DashboardConfig)
