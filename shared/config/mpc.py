"""The thrust MPC (services/mpc). Owned by the MPC issue."""

from __future__ import annotations

from typing import Literal

from shared.config.base import Config


class MpcConfig(Config, frozen=True, kw_only=True):
    """Settings of the mpc service."""

    mode: Literal["none", "nominal", "crd"] = "nominal"
