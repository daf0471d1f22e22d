"""The web dashboard (web/)."""

from __future__ import annotations

from shared.config.base import Config


class DashboardConfig(Config, frozen=True, kw_only=True):
    """Where the dashboard listens and how fast it redraws (never faster than it can drop)."""

    host: str = "127.0.0.1"
    port: int = 8080
    render_hz: float = 20.0
