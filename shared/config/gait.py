"""The gait service (services/gait). Owned by the gait issue."""

from __future__ import annotations

from shared.config.base import Config


class GaitConfig(Config, frozen=True, kw_only=True):
    """Settings of the gait service."""

    default_gait: str = "trot"
