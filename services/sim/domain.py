"""One episode's plant variation, drawn from ``sim.domain`` with the episode seed.

The draw order is fixed (mass, friction, kp, thrust, latency, x, y), one uniform sample each
from ``numpy.random.default_rng(seed)``, so a seed names exactly one plant, whatever the
ranges are (a fixed range still consumes its sample).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from shared.config.robot import RobotParams
from shared.config.sim import DomainConfig, Range


@dataclass(frozen=True)
class DomainSample:
    """The values one episode runs with (see ``shared.config.sim.DomainConfig``)."""

    seed: int
    mass_scale: float
    friction: float
    servo_kp_scale: float
    thrust_scale: float
    latency_ticks: int
    init_xy_offset_m: tuple[float, float]

    def as_gauges(self) -> dict[str, float]:
        """The sample as Health gauges (``domain_*``)."""
        return {
            "domain_seed": float(self.seed),
            "domain_mass_scale": self.mass_scale,
            "domain_friction": self.friction,
            "domain_servo_kp_scale": self.servo_kp_scale,
            "domain_thrust_scale": self.thrust_scale,
            "domain_latency_ticks": float(self.latency_ticks),
        }


def _uniform(rng: np.random.Generator, rng_range: Range) -> float:
    lo, hi = rng_range
    u = float(rng.random())
    return lo + (hi - lo) * u


def sample_domain(
    cfg: DomainConfig,
    robot: RobotParams,
    seed: int,
    extra_xy_offset_m: tuple[float, float] = (0.0, 0.0),
) -> DomainSample:
    """Draw the episode's plant from ``cfg`` with ``seed``; add ``extra_xy_offset_m`` (a reset's)."""
    rng = np.random.default_rng(seed)
    friction_range = cfg.friction or (robot.contact.foot_friction, robot.contact.foot_friction)
    mass = _uniform(rng, cfg.mass_scale)
    friction = _uniform(rng, friction_range)
    kp = _uniform(rng, cfg.servo_kp_scale)
    thrust = _uniform(rng, cfg.thrust_scale)
    lat_lo, lat_hi = cfg.latency_ticks
    latency = int(rng.integers(lat_lo, lat_hi + 1))
    x = _uniform(rng, cfg.init_xy_offset_m[0]) + extra_xy_offset_m[0]
    y = _uniform(rng, cfg.init_xy_offset_m[1]) + extra_xy_offset_m[1]
    return DomainSample(
        seed=seed,
        mass_scale=mass,
        friction=friction,
        servo_kp_scale=kp,
        thrust_scale=thrust,
        latency_ticks=latency,
        init_xy_offset_m=(x, y),
    )
