"""The PyBullet plant (services/sim). Owned by the simulator issue."""

from __future__ import annotations

from shared.config.base import Config


class SimConfig(Config, frozen=True, kw_only=True):
    """Settings of the sim service."""

    seed: int = 0
