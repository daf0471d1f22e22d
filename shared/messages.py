"""Every message on the bus, as frozen msgspec Structs encoded as JSON.

Conventions, fixed once here:

* Units are in field names (``_m``, ``_rad``, ``_rad_s``, ``_n``, ``_nm``, ``_s``).
* World frame W: z up, x forward at start. Body frame B: origin at the base link origin,
  x forward, y left, z up.
* Quaternions are ordered (x, y, z, w) (PyBullet, Pinocchio, Foxglove), and rotate B into W.
* Euler angles are (roll, pitch, yaw), intrinsic Z-Y-X (yaw first), of B relative to W.
* Flat per-leg vectors follow ``shared.layout`` (legs FL, FR, RL, RR; joints hip_frontal,
  hip_sagittal, knee; 3-vectors leg-major).
* ``tick`` in a command is the tick of the RobotState it answers (DESIGN.md, ticks).

Decoding validates lengths and ranges (``msgspec.Meta``) and finiteness, so a subscriber only
ever sees well-formed messages; every string, variable-length array and map from the bus is
bounded (``Name``: 128 characters, ``Text``: 2048, ``Series``: 1000 floats, Health's maps 256
entries), so none can make a handler hold, log or answer an unbounded one; ``shared.bus``
counts the rest. Finiteness comes with JSON: it has no NaN or Infinity, msgspec encodes a
non-finite float as ``null`` and refuses ``null`` (and a number beyond the float range) where a
float is declared. Constructing a message checks nothing (a service's own messages are not
validated again on its hot path); :func:`check_finite` checks one explicitly.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

import msgspec

from shared.layout import N_JOINTS, N_LEGS, N_PROPS

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]
Legs4f = Annotated[tuple[float, ...], msgspec.Meta(min_length=N_LEGS, max_length=N_LEGS)]
Legs4b = Annotated[tuple[bool, ...], msgspec.Meta(min_length=N_LEGS, max_length=N_LEGS)]
Legs4i = Annotated[tuple[int, ...], msgspec.Meta(min_length=N_LEGS, max_length=N_LEGS)]
Joints12 = Annotated[tuple[float, ...], msgspec.Meta(min_length=N_JOINTS, max_length=N_JOINTS)]
Legs3x4 = Annotated[tuple[float, ...], msgspec.Meta(min_length=3 * N_LEGS, max_length=3 * N_LEGS)]
Props4 = Annotated[tuple[float, ...], msgspec.Meta(min_length=N_PROPS, max_length=N_PROPS)]
Tick = Annotated[int, msgspec.Meta(ge=0)]
NonNeg = Annotated[float, msgspec.Meta(ge=0.0)]
Probability = Annotated[float, msgspec.Meta(ge=0.0, le=1.0)]

ControllerMode = Literal["none", "nominal", "crd"]
Name = Annotated[str, msgspec.Meta(max_length=128)]  # ids, names, statuses
Text = Annotated[str, msgspec.Meta(max_length=2048)]  # reasons, details
Series = Annotated[tuple[float, ...], msgspec.Meta(max_length=1000)]  # e.g. an MPC prediction


def check_finite(msg: msgspec.Struct) -> None:
    """Raise ValueError if any float (or float tuple) field of ``msg`` holds NaN or Inf.

    Not called on construction or decode (see the module docstring); for code that builds a
    message from outside input and wants the error before it is sent.
    """
    for name in msg.__struct_fields__:
        value = getattr(msg, name)
        if isinstance(value, float):
            bad = not math.isfinite(value)
        elif isinstance(value, tuple) and value and isinstance(value[0], float):
            bad = not all(map(math.isfinite, value))
        else:
            continue
        if bad:
            raise ValueError(f"{type(msg).__name__}.{name} must be finite")


class Msg(msgspec.Struct, frozen=True, kw_only=True):
    """Base of every bus message: frozen, keyword-only; decoded floats are finite."""


class RobotState(Msg, frozen=True, kw_only=True):
    """The plant's state at ``tick`` (sim or hardware), published at the control rate.

    Ground-truth fields (contacts, contact forces, angular acceleration) are ``None`` on
    hardware, which cannot measure them: absent, not zeros pretending to be data.
    """

    tick: Tick
    t_s: NonNeg
    base_pos_m: Vec3  # W
    base_quat_xyzw: Quat  # B -> W
    base_rpy_rad: Vec3  # roll, pitch, yaw (Z-Y-X)
    base_lin_vel_m_s: Vec3  # W
    base_ang_vel_rad_s: Vec3  # B
    joint_pos_rad: Joints12
    joint_vel_rad_s: Joints12
    joint_torque_nm: Joints12
    foot_pos_body_m: Legs3x4  # B, from the base origin
    thrust_n: Props4  # applied (after the motor lag), along each propeller axis
    prop_speed_rad_s: Props4
    push_force_world_n: Vec3  # W, active push (zero when none)
    foot_contact: Legs4b | None = None  # ground truth
    foot_force_world_n: Legs3x4 | None = None  # ground truth, normal + friction, W
    base_ang_acc_rad_s2: Vec3 | None = None  # ground truth, B, mean over the last control period
    joint_cmd_age_ticks: Annotated[int, msgspec.Meta(ge=-1)] = -1  # -1: none applied yet
    thrust_cmd_age_ticks: Annotated[int, msgspec.Meta(ge=-1)] = -1
    estop: bool = False


class JointCommand(Msg, frozen=True, kw_only=True):
    """Joint position targets for the servos, answering RobotState ``tick``."""

    tick: Tick
    joint_pos_rad: Joints12


class ThrustCommand(Msg, frozen=True, kw_only=True):
    """Thrust per propeller along its axis (outward), and the matching speed v = sqrt(f / c_f)."""

    tick: Tick
    thrust_n: Annotated[tuple[NonNeg, ...], msgspec.Meta(min_length=N_PROPS, max_length=N_PROPS)]
    prop_speed_rad_s: Annotated[
        tuple[NonNeg, ...], msgspec.Meta(min_length=N_PROPS, max_length=N_PROPS)
    ]


class CrdPrediction(Msg, frozen=True, kw_only=True):
    """The CRD network's per-leg output and the residual it implies, for RobotState ``tick``."""

    tick: Tick
    force_body_n: Legs3x4  # F_i,NN in B (before multiplying by the contact probability)
    contact_prob: Annotated[tuple[Probability, ...], msgspec.Meta(min_length=4, max_length=4)]
    residual_ang_acc_rad_s2: Vec3  # B: I^-1 sum_i C_i (d_i x F_i)
    model_id: Name
    infer_us: NonNeg
    # d(residual)/d(thrust_i) [rad/s^2 per N], 3x4 row-major (axis x, y, z; prop FL, FR, RL,
    # RR): how the residual moves with each leg's thrust input, so the MPC can linearise the
    # learned model in its decision variable. Zeros: not computed.
    residual_thrust_jacobian: Annotated[
        tuple[float, ...], msgspec.Meta(min_length=3 * N_PROPS, max_length=3 * N_PROPS)
    ] = (0.0,) * (3 * N_PROPS)
    # The largest |z-score| of this tick's input features against the model's training split
    # (its normalisation): how far outside its data the network is answering. 0: not computed.
    feature_z_max: NonNeg = 0.0


class MpcDiagnostics(Msg, frozen=True, kw_only=True):
    """What the MPC did at ``tick``: the mode it used, how the solve went, what it predicts."""

    tick: Tick
    mode_requested: ControllerMode
    mode_used: ControllerMode
    fallback_reason: Text = ""  # why mode_used differs from mode_requested
    status: Name  # solver status ("solved", ...), or "skipped" in mode none
    iterations: Annotated[int, msgspec.Meta(ge=0)]
    solve_us: NonNeg
    horizon_dt_s: NonNeg
    pred_roll_rad: Series  # x_1..x_H
    pred_pitch_rad: Series
    pred_yaw_rad: Series
    residual_ang_acc_rad_s2: Vec3  # the residual used (zeros when nominal)
    residual_age_ticks: Annotated[int, msgspec.Meta(ge=-1)] = -1  # -1: none used
    thrust_n: Props4


class GaitPhase(Msg, frozen=True, kw_only=True):
    """The gait's schedule and targets at ``tick``."""

    tick: Tick
    gait: Name
    phase: Annotated[
        tuple[Annotated[float, msgspec.Meta(ge=0.0, le=1.0)], ...],
        msgspec.Meta(min_length=4, max_length=4),
    ]  # per-leg phase within its cycle, [0, 1)
    stance: Legs4b
    foot_target_body_m: Legs3x4
    cmd_vel: Vec3  # vx m/s, vy m/s, yaw rate rad/s, in B
    ik_ok: Legs4b = (True, True, True, True)  # False: target unreachable, closest pose used


class Push(Msg, frozen=True, kw_only=True):
    """An external force on the base's CoM, in W, from ``start_s`` (sim time) for ``duration_s``.

    ``start_s`` None means "at the next tick". The plant answers with a PushAck.
    """

    force_world_n: Vec3
    duration_s: Annotated[float, msgspec.Meta(gt=0.0)]
    start_s: NonNeg | None = None
    push_id: Name = ""


class PushAck(Msg, frozen=True, kw_only=True):
    """The plant's answer to a Push: accepted, or refused with the reason."""

    push_id: Name
    accepted: bool
    reason: Text = ""
    start_s: float = 0.0


class ModeCommand(Msg, frozen=True, kw_only=True):
    """Select the thrust controller (``control/mode``)."""

    mode: ControllerMode


class GaitCommand(Msg, frozen=True, kw_only=True):
    """Select the gait and velocity command (``control/gait``); ``stand`` holds the feet down."""

    gait: Name
    vx_m_s: float = 0.0
    vy_m_s: float = 0.0
    yaw_rate_rad_s: float = 0.0
    stand: bool = False


class EStop(Msg, frozen=True, kw_only=True):
    """Emergency stop: engaged (on ``control/estop``), thrust 0 and the plant takes the legs to
    its e-stop pose and holds them (``shared.inbox``); released (on ``control/estop/release``),
    back through the stand pose."""

    engaged: bool
    reason: Text = ""


class ResetRequest(Msg, frozen=True, kw_only=True):
    """Reset the plant (queryable ``control/reset``)."""

    seed: Annotated[int, msgspec.Meta(ge=0)] = 0
    base_xy_offset_m: tuple[float, float] = (0.0, 0.0)


class ResetReply(Msg, frozen=True, kw_only=True):
    """The plant's answer to a ResetRequest."""

    ok: bool
    tick: Tick = 0
    reason: Text = ""


class ArmRequest(Msg, frozen=True, kw_only=True):
    """Arm (thrust allowed) or disarm (thrust zero) the thrusters (queryable ``control/arm``).

    A request with an answer, never fire-and-forget; disarming is also possible through
    ``control/estop`` (engaged disarms). Only the hardware plant serves it.
    """

    arm: bool
    reason: Text = ""  # who and why, for the log


class ArmReply(Msg, frozen=True, kw_only=True):
    """The plant's answer to an ArmRequest: armed afterwards or not, and why not."""

    accepted: bool
    armed: bool
    reason: Text = ""


class Health(Msg, frozen=True, kw_only=True):
    """A service's vital signs, published at 2 Hz by the runtime."""

    service: Name
    pid: int
    uptime_s: NonNeg
    loop_hz: NonNeg  # handled messages (or ticks) per second over the last window
    handler_us_p50: NonNeg
    handler_us_p99: NonNeg
    handled: Annotated[int, msgspec.Meta(ge=0)]
    drops: Annotated[dict[Name, int], msgspec.Meta(max_length=256)]  # "<topic>:<kind>" -> n
    status: Literal["ok", "degraded", "fault"] = "ok"
    detail: Text = ""
    extra: Annotated[dict[Name, float], msgspec.Meta(max_length=256)] = {}  # service gauges


ALL_MESSAGES: tuple[type[Msg], ...] = (
    RobotState,
    JointCommand,
    ThrustCommand,
    CrdPrediction,
    MpcDiagnostics,
    GaitPhase,
    Push,
    PushAck,
    ModeCommand,
    GaitCommand,
    EStop,
    ResetRequest,
    ResetReply,
    Health,
)
