"""Per-service config sections. Each service's engineers own their struct here.

Kept small on purpose: a field belongs here only when a service reads it.
"""

from __future__ import annotations

from shared.config.base import Config


class SimConfig(Config, frozen=True, kw_only=True):
    """The PyBullet plant (services/sim)."""

    seed: int = 0


class GaitConfig(Config, frozen=True, kw_only=True):
    """The gait service (services/gait)."""

    default_gait: str = "trot"


class MpcConfig(Config, frozen=True, kw_only=True):
    """The thrust MPC (services/mpc)."""

    mode: str = "nominal"


class CrdConfig(Config, frozen=True, kw_only=True):
    """The CRD inference service (services/crd)."""

    checkpoint: str = "models/crd_default.pt"
