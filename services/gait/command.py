"""What the gait is asked to do, and the smoothing between the request and the feet.

A :class:`Command` names a gait (or ``stand``) and a velocity in the body's yaw frame
(vx, vy [m/s], yaw rate [rad/s]). :class:`VelocityRamp` moves the velocity actually used toward
the commanded one at bounded accelerations; :class:`VelocityFilter` low-passes the measured
base velocity after rotating it from the world frame W into the yaw frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from shared.config.gait import STAND

Vel3 = tuple[float, float, float]  # vx, vy [m/s], yaw rate [rad/s]
_ZERO3: Vel3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True, slots=True)
class Command:
    """A gait name and a velocity command (vx, vy [m/s], yaw rate [rad/s]) in the yaw frame."""

    gait: str = STAND
    vx_m_s: float = 0.0
    vy_m_s: float = 0.0
    yaw_rate_rad_s: float = 0.0

    @property
    def is_stand(self) -> bool:
        """True for the built-in stand mode."""
        return self.gait == STAND

    def velocity(self) -> Vel3:
        """vx, vy, yaw rate; zero when standing."""
        if self.is_stand:
            return _ZERO3
        return self.vx_m_s, self.vy_m_s, self.yaw_rate_rad_s


class VelocityRamp:
    """The velocity in use, (vx, vy, yaw rate), slewed toward a target at bounded rates."""

    def __init__(self, accel_m_s2: float, yaw_accel_rad_s2: float) -> None:
        self._rate = (accel_m_s2, accel_m_s2, yaw_accel_rad_s2)
        self.value: Vel3 = _ZERO3

    def reset(self) -> None:
        """Back to zero velocity."""
        self.value = _ZERO3

    def update(self, target: Vel3, dt_s: float) -> Vel3:
        """Move toward ``target`` by at most rate * ``dt_s``; return the new value."""
        (vx, vy, vw), (tx, ty, tw), (rx, ry, rw) = self.value, target, self._rate
        self.value = (
            vx + min(max(tx - vx, -rx * dt_s), rx * dt_s),
            vy + min(max(ty - vy, -ry * dt_s), ry * dt_s),
            vw + min(max(tw - vw, -rw * dt_s), rw * dt_s),
        )
        return self.value

    @property
    def is_zero(self) -> bool:
        """True when every component is exactly zero (the ramp lands on its target exactly)."""
        return not any(self.value)


class VelocityFilter:
    """First-order low-pass of the measured horizontal base velocity in the yaw frame [m/s]."""

    def __init__(self, tau_s: float) -> None:
        self._tau_s = tau_s
        self.value = (0.0, 0.0)
        self._primed = False

    def reset(self) -> None:
        """Forget the history; the next sample is taken as is."""
        self.value = (0.0, 0.0)
        self._primed = False

    def update(
        self, vx_world_m_s: float, vy_world_m_s: float, yaw_rad: float, dt_s: float
    ) -> tuple[float, float]:
        """Rotate the measured (vx, vy) in W by -yaw into the yaw frame and filter it."""
        c, s = math.cos(yaw_rad), math.sin(yaw_rad)
        vx, vy = vx_world_m_s, vy_world_m_s
        sx, sy = c * vx + s * vy, -s * vx + c * vy
        if not self._primed:
            self.value, self._primed = (sx, sy), True
        else:
            alpha = dt_s / (self._tau_s + dt_s) if self._tau_s + dt_s > 0.0 else 1.0
            x, y = self.value
            self.value = (x + alpha * (sx - x), y + alpha * (sy - y))
        return self.value


class HeadingHold:
    """Integrates the commanded yaw rate into a heading and returns a yaw-rate correction.

    ``correction = gain * wrap(heading_ref - yaw)`` [rad/s], capped; the reference follows the
    measured yaw while not walking, so a stop or restart never carries an old heading error.
    """

    def __init__(self, gain_1_s: float, max_rad_s: float) -> None:
        self._gain = gain_1_s
        self._max = max_rad_s
        self._ref: float | None = None

    def reset(self) -> None:
        """Take the next measured yaw as the reference."""
        self._ref = None

    def update(self, yaw_rad: float, yaw_rate_cmd_rad_s: float, dt_s: float, active: bool) -> float:
        """The yaw-rate correction for this tick (0 while inactive)."""
        if not active or self._ref is None:
            self._ref = yaw_rad
            return 0.0
        self._ref += yaw_rate_cmd_rad_s * dt_s
        error = math.remainder(self._ref - yaw_rad, math.tau)
        return max(-self._max, min(self._max, self._gain * error))
