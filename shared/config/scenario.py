"""A scenario: what one headless episode does (configs/scenarios/*.yaml)."""

from __future__ import annotations

from typing import Annotated

import msgspec

from shared.config.base import Config


class PushSpec(Config, frozen=True, kw_only=True):
    """One scheduled push on the base, world frame."""

    start_s: Annotated[float, msgspec.Meta(ge=0.0)]
    duration_s: Annotated[float, msgspec.Meta(gt=0.0)]
    force_n: tuple[float, float, float]


class ScenarioConfig(Config, frozen=True, kw_only=True):
    """Duration, gait, velocity command and scheduled pushes of one episode."""

    name: str = "stand"
    duration_s: Annotated[float, msgspec.Meta(gt=0.0)] = 10.0
    gait: str = "stand"
    cmd_vel: tuple[float, float, float] = (0.0, 0.0, 0.0)  # vx m/s, vy m/s, yaw rate rad/s
    pushes: tuple[PushSpec, ...] = ()
