"""The base of every config struct: frozen, keyword-only, unknown fields rejected."""

from __future__ import annotations

import msgspec


class Config(msgspec.Struct, frozen=True, kw_only=True, forbid_unknown_fields=True):
    """Frozen typed configuration loaded from YAML (see shared.config.loader)."""
