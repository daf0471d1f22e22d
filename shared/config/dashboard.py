"""The web dashboard (web/) and its optional rerun bridge (web/rerun_bridge.py)."""

from __future__ import annotations

import ipaddress
from typing import Annotated, Literal

import msgspec

from shared.config.base import Config

Hz = Annotated[float, msgspec.Meta(gt=0.0, le=240.0)]
Port = Annotated[int, msgspec.Meta(ge=1, le=65535)]


class DashboardConfig(Config, frozen=True, kw_only=True):
    """Where the dashboard listens and how fast it redraws (never faster than it can drop).

    The 3D scene redraws at ``render_hz`` and the charts at ``chart_hz`` (changeable in the page
    up to ``render_hz``), both from the newest values only, and never faster in sim time than
    that (a plant slower than real time is drawn at its own pace). ``history_s`` bounds the chart
    ring buffers and the largest time window. The rerun bridge serves gRPC on ``rerun_grpc_port``
    and its web viewer on ``rerun_web_port``, both on ``host``.

    These rates bound what the dashboard sends, not what the browser draws: viser's page draws
    every animation frame for 250 ms after each scene update, so at any ``render_hz`` above
    4 Hz it draws as often as it can (without a GPU, 70-80 ms of CPU per frame on a 2-core
    VM). What keeps a browser from slowing the controllers is its priority below theirs
    (``scheduling``).
    """

    host: str = "127.0.0.1"
    # Whether the page offers Push, E-STOP and Control. The page has no login, so "auto" shows
    # them only on a loopback host; true (YAML on) or false (off) decides for any host.
    controls: bool | Literal["auto"] = "auto"
    port: Port = 8080
    render_hz: Hz = 20.0
    chart_hz: Hz = 5.0
    window_s: Annotated[float, msgspec.Meta(gt=0.0)] = 10.0
    history_s: Annotated[float, msgspec.Meta(gt=0.0, le=600.0)] = 60.0
    chart_decimation: Annotated[int, msgspec.Meta(ge=1)] = 5  # keep every Nth state for charts
    thrust_arrow_m_per_n: Annotated[float, msgspec.Meta(gt=0.0)] = 0.02
    push_arrow_m_per_n: Annotated[float, msgspec.Meta(gt=0.0)] = 0.02
    nice: Annotated[int, msgspec.Meta(ge=0, le=19)] = 10  # CPU priority below the controllers'
    rerun_grpc_port: Port = 9876
    rerun_web_port: Port = 9090
    rerun_hz: Hz = 50.0


def is_loopback(host: str) -> bool:
    """Whether ``host`` (an address or ``localhost``) is served to this machine only."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:  # a name other than localhost: it may resolve to anything
        return False


def controls_shown(cfg: DashboardConfig) -> bool:
    """Whether the page offers its controls (see ``DashboardConfig.controls``)."""
    if cfg.controls == "auto":
        return is_loopback(cfg.host)
    return cfg.controls
