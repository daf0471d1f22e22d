"""The gait service (services/gait): gait patterns and the controller's gains.

Each gait lives in ``configs/gaits/<name>.yaml`` (a :class:`GaitParams`) and is included by name
from ``configs/gaits/service.yaml`` into :attr:`GaitConfig.gaits`. The name ``stand`` is not a
gait file: it is the built-in mode "every leg in stance at the nominal pose".

Frames: foot references are in the body frame B (x forward, y left, z up, origin at the base
link origin); velocity commands in the body's yaw frame. Phases are fractions of one gait cycle.
Defaults here equal the shipped YAML; the YAML is what runs.
"""

from __future__ import annotations

from typing import Annotated, Literal

import msgspec

from shared.config.base import Config
from shared.layout import N_LEGS

Fraction = Annotated[float, msgspec.Meta(ge=0.0, lt=1.0)]
Positive = Annotated[float, msgspec.Meta(gt=0.0)]
NonNegative = Annotated[float, msgspec.Meta(ge=0.0)]
Offsets = Annotated[tuple[Fraction, ...], msgspec.Meta(min_length=N_LEGS, max_length=N_LEGS)]

#: The reserved gait name for "all legs in stance at the nominal pose".
STAND = "stand"


class GaitParams(Config, frozen=True, kw_only=True):
    """One periodic gait: timing, foot reference, swing height and feedback gains.

    A leg's phase is ``frac(global_phase + phase_offsets[leg])``; it is in stance while its phase
    is below ``duty_factor`` and in swing after. Offsets follow ``shared.layout.LEGS``.
    """

    frequency_hz: Positive  # gait cycles per second (1 / period)
    duty_factor: Annotated[float, msgspec.Meta(gt=0.0, lt=1.0)]  # stance share of the cycle
    phase_offsets: Offsets  # per leg, fraction of a cycle
    foot_y_m: NonNegative  # |y| of the foot reference from the body centreline, B
    foot_x_offset_m: float = 0.0  # shift of the footprint, which is centred on the CoM in x
    swing_clearance_m: Positive = 0.05  # apex of the swing above the lift-off/touch-down line
    raibert_gain_s: NonNegative = 0.03  # k in p_d = p_ref + v T/2 + k (v - v_d)
    k_pitch: NonNegative = 1.0  # posture correction gains [1/rad] (dz = lever * k * angle)
    k_roll: NonNegative = 1.0
    max_speed_m_s: Positive = 0.5  # |v_d| is clamped to this (per axis)
    max_yaw_rate_rad_s: Positive = 1.0

    def __post_init__(self) -> None:
        if any(offset > self.duty_factor for offset in self.phase_offsets):
            # At a cycle boundary (global phase 0, where switches happen) leg i is at phase
            # offset_i: it must be in stance or exactly at lift-off, never mid-swing.
            raise ValueError("phase_offsets must not exceed duty_factor (no leg mid-swing at 0)")


class IkConfig(Config, frozen=True, kw_only=True):
    """Damped-least-squares IK per leg (services/gait/ik.py)."""

    damping_m: Positive = 0.005  # lambda^2 = damping^2 + |e|^2 in (J J^T + lambda^2 I), J in m/rad
    max_iters: Annotated[int, msgspec.Meta(ge=1)] = 20  # per tick, warm-started
    tol_m: Positive = 1e-5  # stop when every leg's foot error is below this
    reach_tol_m: Positive = 1e-3  # a leg is "reachable" when its final error is below this
    max_step_rad: Positive = 0.5  # per-iteration joint step cap


class GaitConfig(Config, frozen=True, kw_only=True):
    """Settings of the gait service: the gait table and what every gait shares."""

    gaits: dict[str, GaitParams] = msgspec.field(default_factory=dict)  # ``stand`` is built in
    ik: IkConfig = IkConfig()
    body_height_m: Positive | None = None  # None: the robot's nominal stand height
    height_rate_m_s: Positive = 0.05  # slew rate of stance feet toward the nominal height
    start_delay_s: NonNegative = 0.5  # stand this long after a (re)start before stepping
    accel_limit_m_s2: Positive = 0.5  # ramp of the commanded velocity (vx, vy)
    yaw_accel_limit_rad_s2: Positive = 2.0
    heading_gain_1_s: NonNegative = 1.0  # heading hold: yaw-rate correction per rad of error
    max_heading_rate_rad_s: Positive = 0.3  # cap of that correction
    stance_speed_gain: NonNegative = 1.0  # stance feet move at v_d + gain (v_d - v)
    velocity_filter_tau_s: NonNegative = 0.1  # low-pass on the measured velocity for Raibert
    raibert_horizon: Literal["stance", "period"] = "stance"  # what T is in v T / 2
    max_step_m: Positive = 0.12  # |p_d - p_ref| cap, per axis, B
    max_dz_m: Positive = 0.03  # |posture correction| cap per foot
    stand_k_pitch: NonNegative = 1.0  # posture gains while standing
    stand_k_roll: NonNegative = 1.0
    servo_feedforward: bool = True  # offset targets by the expected load / kp (servo_ff.py)
    load_ramp_s: NonNegative = 0.03  # feedforward load in after touch-down / out before lift-off
    max_ff_offset_rad: Positive = 0.3  # cap of the feedforward offset per joint

    def __post_init__(self) -> None:
        if STAND in self.gaits:
            raise ValueError(f"gait name {STAND!r} is reserved for the built-in stand mode")

    def names(self) -> tuple[str, ...]:
        """Every selectable gait name, ``stand`` included."""
        return (STAND, *sorted(self.gaits))
