"""The PyBullet plant (services/sim): physics, domain randomisation, push limits, safety.

``sim.domain`` holds RANGES ``[lo, hi]``; every reset draws one value from each with the
episode seed (``sim.seed`` or the seed of a reset request), so data collection can randomise
the plant and the transfer experiment (E5) can move it away from the nominal robot. A range
with ``lo == hi`` is a fixed value. The defaults are the nominal robot.
"""

from __future__ import annotations

from typing import Annotated, Literal

import msgspec

from shared.config.base import Config

Positive = Annotated[float, msgspec.Meta(gt=0.0)]
NonNegative = Annotated[float, msgspec.Meta(ge=0.0)]
Range = tuple[float, float]
TickRange = tuple[int, int]


def _check_range(name: str, rng: Range | TickRange, low: float | None = None) -> None:
    lo, hi = rng
    if lo > hi:
        raise ValueError(f"{name}: lower bound {lo} above upper bound {hi}")
    if low is not None and lo < low:
        raise ValueError(f"{name}: {lo} below the allowed minimum {low}")


class DomainConfig(Config, frozen=True, kw_only=True):
    """Per-episode plant variations, each a ``[lo, hi]`` range sampled from the seed.

    * ``mass_scale``: every link's mass AND inertia scaled (uniform density change).
    * ``friction``: foot friction coefficient; null means ``robot.contact.foot_friction``.
    * ``servo_kp_scale``: scales every servo's proportional gain.
    * ``thrust_scale``: actual thrust / nominal ``c_f v^2`` (a mis-identified c_f).
    * ``latency_ticks``: command delay in control ticks, for joint AND thrust commands
      (REFERENCE.md: 0-8 ms actuation delay = 0-4 ticks at 500 Hz).
    * ``init_xy_offset_m``: ``[[x_lo, x_hi], [y_lo, y_hi]]`` initial base position offset.
    """

    mass_scale: Range = (1.0, 1.0)
    friction: Range | None = None
    servo_kp_scale: Range = (1.0, 1.0)
    thrust_scale: Range = (1.0, 1.0)
    latency_ticks: TickRange = (0, 0)
    init_xy_offset_m: tuple[Range, Range] = ((0.0, 0.0), (0.0, 0.0))

    def __post_init__(self) -> None:
        _check_range("mass_scale", self.mass_scale, 0.1)
        if self.friction is not None:
            _check_range("friction", self.friction, 0.0)
        _check_range("servo_kp_scale", self.servo_kp_scale, 0.0)
        _check_range("thrust_scale", self.thrust_scale, 0.0)
        _check_range("latency_ticks", self.latency_ticks, 0)
        _check_range("init_xy_offset_m[x]", self.init_xy_offset_m[0])
        _check_range("init_xy_offset_m[y]", self.init_xy_offset_m[1])


class PushLimits(Config, frozen=True, kw_only=True):
    """What a push on the base may be; anything outside is refused with the reason, never clipped.

    60 N is 4x the paper's 15 N test push (~0.9 g on 6.7 kg); 2 s is 4x its duration. A flood
    of requests is bounded too: at most ``max_pending`` accepted pushes not yet over (the plant
    looks them up every physics step), and at most ``max_per_s`` accepted in any second of sim
    time; the rest are refused (counted in the plant's Health) and cost only their validation.
    """

    max_force_n: Positive = 60.0
    max_duration_s: Positive = 2.0
    max_lead_s: Positive = 60.0  # how far in the future a push may be scheduled
    max_pending: Annotated[int, msgspec.Meta(ge=1)] = 8
    max_per_s: Annotated[int, msgspec.Meta(ge=1)] = 10


class FallConfig(Config, frozen=True, kw_only=True):
    """When the plant declares a fall (``shared.fall``): ``|roll|`` or ``|pitch|`` above
    ``max_tilt_deg``, or the base below ``min_height_fraction`` of the stand height, on every
    state for ``hold_s``. Then thrust 0, the joints held where they are, health ``fault``, every
    command refused until a reset (``shared.inbox``). The defaults are the evaluations' fall
    criterion (``thrustwalk.metrics``) plus the hold, so the plant never declares a fall in a
    trial they count as recovered.

    On the wall clock (the stack as users run it) only, unless ``in_lockstep``: a lockstep
    episode is judged by its runner's own fall criterion and runs to its end after a fall, and
    a fallen trial's episode metrics (its peak roll, its roll RMSE) include the states after
    it, which a plant that stops would change.
    """

    enabled: bool = True
    in_lockstep: bool = False  # also in lockstep runs (``thrustwalk run``, the evaluations)
    max_tilt_deg: Annotated[float, msgspec.Meta(gt=0.0, le=180.0)] = 60.0
    min_height_fraction: Annotated[float, msgspec.Meta(ge=0.0, le=1.0)] = 0.5
    hold_s: NonNegative = 0.02


class SafetyConfig(Config, frozen=True, kw_only=True):
    """What the plant does when commands stop or the e-stop is engaged (``shared.inbox``).

    Timeouts and ramps are in sim time (ticks), so lockstep runs stay deterministic. The e-stop
    is a controlled stop: thrust 0 at once, the joint targets ramp (smoothstep) from where they
    were to the e-stop pose over ``estop_ramp_s`` (longer if a target would move faster than
    ``estop_max_joint_speed_rad_s``) and hold it; on release they ramp back to the stand pose
    the same way, and from the stand pose to the controllers' first new commands over
    ``estop_resume_s``. The e-stop pose (``estop_pose``): ``stand``, the robot's stand pose (each
    foot under its hip); ``centred``, the same with the feet moved fore-aft to centre them on
    the CoM, where the gait's footprint puts them, so a stop from a trot does not drag the
    stance feet; either lowered by ``estop_crouch_m`` (a crouch). A controller that stops
    commanding (killed, or the bus between it and the plant gone) gets the same stop after
    ``controller_lost_s``; its next joint command releases it. A plant without a Zenoh router
    for ``router_lost_s`` of wall time (the operators' way to it, e-stop included) gets it too,
    until the router is back (``shared.router_watch``).
    """

    joint_cmd_timeout_s: Positive = 0.1  # then hold the last target (stand pose if none yet)
    # no joint command for this long after the controllers had commanded: the controlled stop
    # (as the e-stop), and back as from a release when joint commands come again [s]
    controller_lost_s: Positive = 0.2
    thrust_cmd_timeout_s: Positive = 0.1  # then thrust target 0
    router_lost_s: NonNegative = 0.5  # wall clock without a router: the controlled stop (0: off)
    estop_ramp_s: Positive = 0.3  # engaged: to the e-stop pose; released: back to the stand pose
    estop_max_joint_speed_rad_s: Positive = 2.0  # peak target speed of those ramps
    estop_resume_s: Positive = 0.1  # released: from the stand pose to the controllers' commands
    estop_pose: Literal["stand", "centred"] = "centred"
    estop_crouch_m: NonNegative = 0.0  # the e-stop pose's body this much below the stand's
    fall: FallConfig = FallConfig()


class DeadlineConfig(Config, frozen=True, kw_only=True):
    """When the realtime loop's missed deadlines turn the plant's Health ``degraded``.

    A tick misses its deadline when it is stepped more than one control period late (an
    overrun) or not at all (skipped: the loop fell more than ``realtime_max_lag_ticks`` behind
    and slipped its clock). When more than ``max_miss_rate`` of the ticks due in the last
    ``window_s`` of wall time missed, Health says ``degraded`` with the numbers; it is ``ok``
    again once the rate is back at or below it.
    """

    window_s: Positive = 2.0
    max_miss_rate: Annotated[float, msgspec.Meta(ge=0.0, le=1.0)] = 0.05


class SimConfig(Config, frozen=True, kw_only=True):
    """Settings of the sim service (configs/sim/default.yaml)."""

    seed: Annotated[int, msgspec.Meta(ge=0)] = 0
    settle_s: NonNegative = 1.5  # pre-roll with the stand pose before tick 0 (not published)
    gravity_m_s2: NonNegative = 9.81
    solver_iterations: Annotated[int, msgspec.Meta(ge=1)] = 50
    ground_friction: Positive = 1.0  # PyBullet multiplies the two bodies' coefficients
    realtime_max_lag_ticks: Annotated[int, msgspec.Meta(ge=1)] = 25  # then skip ahead, count
    deadline: DeadlineConfig = DeadlineConfig()
    domain: DomainConfig = DomainConfig()
    push: PushLimits = PushLimits()
    safety: SafetyConfig = SafetyConfig()
