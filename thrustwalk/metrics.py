"""Episode metrics from the RobotState stream: falls, roll/pitch error, thrust, distance.

One accumulator, used by ``thrustwalk run`` and every ``eval``, so all numbers mean the same.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from shared.messages import RobotState

#: A fall: base below this fraction of the stand height, or |roll| or |pitch| above the angle.
FALL_HEIGHT_FRACTION = 0.5
FALL_TILT_RAD = math.radians(60.0)


@dataclass
class Trace:
    """Time series kept for plots (one entry per state)."""

    t_s: list[float] = field(default_factory=list)
    roll_rad: list[float] = field(default_factory=list)
    pitch_rad: list[float] = field(default_factory=list)
    base_y_m: list[float] = field(default_factory=list)
    base_vy_m_s: list[float] = field(default_factory=list)
    thrust_n: list[tuple[float, ...]] = field(default_factory=list)
    push_y_n: list[float] = field(default_factory=list)


class EpisodeMetrics:
    """Accumulate one episode's states (in tick order) into the ``run --json`` metrics."""

    def __init__(self, stand_height_m: float, keep_trace: bool = False) -> None:
        self._fall_height_m = FALL_HEIGHT_FRACTION * stand_height_m
        self.trace = Trace() if keep_trace else None
        self.ticks = 0
        self.last_tick = -1
        self.t_s = 0.0
        self.fall_time_s: float | None = None
        self._x0: float | None = None
        self._x = 0.0
        self._sq_roll = 0.0
        self._sq_pitch = 0.0
        self._max_roll = 0.0
        self._thrust_sum = 0.0

    def add(self, s: RobotState) -> None:
        """Add one state; states repeated by the plant's lockstep resend are ignored."""
        if s.tick <= self.last_tick:
            return
        self.last_tick = s.tick
        self.ticks += 1
        self.t_s = s.t_s
        roll, pitch, _ = s.base_rpy_rad
        if self._x0 is None:
            self._x0 = s.base_pos_m[0]
        self._x = s.base_pos_m[0]
        self._sq_roll += roll * roll
        self._sq_pitch += pitch * pitch
        self._max_roll = max(self._max_roll, abs(roll))
        self._thrust_sum += sum(s.thrust_n)
        fallen = s.base_pos_m[2] < self._fall_height_m or max(abs(roll), abs(pitch)) > FALL_TILT_RAD
        if fallen and self.fall_time_s is None:
            self.fall_time_s = s.t_s
        if self.trace is not None:
            tr = self.trace
            tr.t_s.append(s.t_s)
            tr.roll_rad.append(roll)
            tr.pitch_rad.append(pitch)
            tr.base_y_m.append(s.base_pos_m[1])
            tr.base_vy_m_s.append(s.base_lin_vel_m_s[1])
            tr.thrust_n.append(s.thrust_n)
            tr.push_y_n.append(s.push_force_world_n[1])

    def summary(self) -> dict[str, float | int | bool | None]:
        """The metrics of ``thrustwalk run --json`` (angles in degrees)."""
        n = max(self.ticks, 1)
        return {
            "ticks": self.ticks,
            "sim_time_s": round(self.t_s, 4),
            "fell": self.fall_time_s is not None,
            "fall_time_s": self.fall_time_s,
            "max_abs_roll_deg": round(math.degrees(self._max_roll), 3),
            "roll_rmse_deg": round(math.degrees(math.sqrt(self._sq_roll / n)), 3),
            "pitch_rmse_deg": round(math.degrees(math.sqrt(self._sq_pitch / n)), 3),
            "mean_thrust_n": round(self._thrust_sum / n, 3),
            "forward_distance_m": round(self._x - (self._x0 or 0.0), 4),
        }


def recovery_time_s(
    t_s: np.ndarray, roll_rad: np.ndarray, after_s: float, band_rad: float, hold_s: float
) -> float | None:
    """Seconds after ``after_s`` until |roll| enters ``band_rad`` and stays for ``hold_s``.

    None when roll never settles (for as long as the trace lasts).
    """
    mask = t_s >= after_s
    ts, rs = t_s[mask], np.abs(roll_rad[mask])
    outside = np.nonzero(rs > band_rad)[0]
    start = 0 if outside.size == 0 else int(outside[-1]) + 1
    if start >= ts.size or ts[-1] - ts[start] < hold_s:
        return None
    return float(ts[start] - after_s)
