"""The MCAP recorder (services/recorder)."""

from __future__ import annotations

from shared.config.base import Config


class RecorderConfig(Config, frozen=True, kw_only=True):
    """What to record and where."""

    key_expr: str = "thrustwalk/**"
    out_dir: str = "recordings"
