"""The CRD inference service (services/crd). Owned by the CRD issue."""

from __future__ import annotations

from shared.config.base import Config


class CrdConfig(Config, frozen=True, kw_only=True):
    """Settings of the crd service."""

    checkpoint: str = "models/crd_default.pt"  # relative to the repo root
