"""The hardware plant (services/hardware): servo buses, flight controller, estimator, safety.

Two files configure it. ``configs/hardware/default.yaml`` (this :class:`HardwareConfig`) says how
the robot is WIRED: which serial port carries which servo IDs, where the flight controller is,
which RC channel drives which ESC, the gains and timeouts. ``configs/robot/calibration.yaml``
(:class:`Calibration`, written by ``thrustwalk calibrate``) says what was MEASURED on this robot:
each joint's zero offset and direction, and the ESC's command-to-rotor-speed table.

Per-joint tuples follow :mod:`shared.layout` (FL, FR, RL, RR x hip_frontal, hip_sagittal, knee).
"""

from __future__ import annotations

from itertools import pairwise
from pathlib import Path
from typing import Annotated

import msgspec
import yaml

from shared.config.base import Config
from shared.config.loader import yaml_load
from shared.config.sim import SafetyConfig
from shared.layout import JOINT_NAMES, N_JOINTS, N_PROPS

Positive = Annotated[float, msgspec.Meta(gt=0.0)]
NonNegative = Annotated[float, msgspec.Meta(ge=0.0)]
ServoId = Annotated[int, msgspec.Meta(ge=0, le=252)]
Register16 = Annotated[int, msgspec.Meta(ge=0, le=16383)]
PwmUs = Annotated[int, msgspec.Meta(ge=800, le=2200)]
Channel = Annotated[int, msgspec.Meta(ge=1, le=8)]
Rpy = tuple[float, float, float]


class ServoBusConfig(Config, frozen=True, kw_only=True):
    """One serial line (e.g. one U2D2) and the joints daisy-chained on it."""

    port: str
    baudrate: Annotated[int, msgspec.Meta(gt=0)] = 4_000_000
    joints: tuple[str, ...]  # joint names of shared.layout.JOINT_NAMES

    def __post_init__(self) -> None:
        unknown = [j for j in self.joints if j not in JOINT_NAMES]
        if unknown:
            raise ValueError(f"servo bus {self.port}: unknown joints {unknown}")


class ServoConfig(Config, frozen=True, kw_only=True):
    """Dynamixel Protocol 2.0 servos (XH540-W270-T: model number 1100), position mode.

    Gains are the servo's own register values (Position P/I/D Gain, ROBOTIS units:
    K_P = P / 128, K_I = I / 65536, K_D = D / 16 in PWM per pulse), not N·m/rad.
    """

    model_number: Annotated[int, msgspec.Meta(ge=0)] = 1100
    ids: Annotated[tuple[ServoId, ...], msgspec.Meta(min_length=N_JOINTS, max_length=N_JOINTS)] = (
        tuple(range(1, N_JOINTS + 1))
    )
    buses: tuple[ServoBusConfig, ...] = (ServoBusConfig(port="/dev/ttyUSB0", joints=JOINT_NAMES),)
    usb_latency_ms: Positive = 1.0  # the adapter's latency timer; sets the reply timeout
    reply_margin_ms: Positive = 1.0  # reply timeout = wire time + 2 x latency + this margin
    return_delay_time_us: Annotated[int, msgspec.Meta(ge=0, le=508)] = 0
    hip_p_gain: Register16 = 800
    hip_i_gain: Register16 = 0
    hip_d_gain: Register16 = 0
    knee_p_gain: Register16 = 800
    knee_i_gain: Register16 = 0
    knee_d_gain: Register16 = 0
    torque_constant_nm_per_a: Positive = 2.409  # 10.6 N·m / 4.4 A stall at 12 V (datasheet)
    read_timeout_s: Positive = 0.05  # a joint without a good reading this long: fault

    def __post_init__(self) -> None:
        if len(set(self.ids)) != N_JOINTS:
            raise ValueError("servo.ids must be 12 distinct IDs")
        named = [j for bus in self.buses for j in bus.joints]
        if sorted(named) != sorted(JOINT_NAMES):
            raise ValueError("servo.buses must name every joint exactly once")


class FlightControllerConfig(Config, frozen=True, kw_only=True):
    """The MAVLink flight controller: IMU (ATTITUDE, SCALED_IMU) and the four ESC outputs.

    ESCs are driven with RC_CHANNELS_OVERRIDE on ``esc_channels`` (1-based, one per prop);
    the FC echoes its outputs in SERVO_OUTPUT_RAW on the same channel numbers.
    """

    url: str = "udpin:127.0.0.1:14550"  # pymavlink URL: udpin:HOST:PORT, /dev/ttyACM0,921600
    source_system: Annotated[int, msgspec.Meta(ge=1, le=255)] = 255  # ArduPilot SYSID_MYGCS
    source_component: Annotated[int, msgspec.Meta(ge=0, le=255)] = 190
    target_system: Annotated[int, msgspec.Meta(ge=1, le=255)] = 1
    target_component: Annotated[int, msgspec.Meta(ge=0, le=255)] = 1
    esc_channels: Annotated[
        tuple[Channel, ...], msgspec.Meta(min_length=N_PROPS, max_length=N_PROPS)
    ] = (1, 2, 3, 4)
    attitude_hz: Positive = 250.0  # requested with MAV_CMD_SET_MESSAGE_INTERVAL
    imu_hz: Positive = 250.0
    outputs_hz: Positive = 100.0  # override rate (and the requested SERVO_OUTPUT_RAW rate)
    heartbeat_timeout_s: Positive = 3.0  # 3 missed 1 Hz heartbeats (1.0 s flaked: jitter > 0)
    attitude_timeout_s: Positive = 0.1
    arm_timeout_s: Positive = 1.0
    imu_mount_rpy_rad: Rpy = (0.0, 0.0, 0.0)  # FC board (FLU) relative to the base frame

    def __post_init__(self) -> None:
        if len(set(self.esc_channels)) != N_PROPS:
            raise ValueError("fc.esc_channels must be 4 distinct channels")


class EstimatorConfig(Config, frozen=True, kw_only=True):
    """Base linear velocity: leg kinematics fused with the IMU (services/hardware/estimator.py)."""

    velocity_tau_s: Positive = 0.05  # complementary filter crossover time constant
    stance_height_sigma_m: Positive = 0.01  # feet this much above the lowest count less
    imu_timeout_s: Positive = 0.05  # older accelerations are not integrated


class HardwareSafetyConfig(Config, frozen=True, kw_only=True):
    """What the hardware plant does on its own, whatever the controllers send."""

    commands: SafetyConfig = SafetyConfig()  # joint: hold; thrust: zero (wall clock ticks)
    max_joint_speed_rad_s: Positive = 2.0  # goal positions move at most this fast
    soft_limit_margin_rad: NonNegative = 0.02  # inside the URDF limits
    shutdown_settle_s: NonNegative = 1.0  # disarmed, holding, before torque off
    max_thrust_n: Annotated[float, msgspec.Meta(gt=0.0)] | None = None  # cap; None: f_max


class EmulatorConfig(Config, frozen=True, kw_only=True):
    """The device emulators (services/hardware/emulators): test tooling, also for ``up``."""

    link_dir: str = "/tmp"  # pty links are LINK_DIR/thrustwalk-{robot}-dxl{i}
    servo_time_constant_s: Positive = 0.02
    servo_speed_limit_rad_s: Positive = 6.0
    attitude_rpy_rad: Rpy = (0.0, 0.0, 0.0)  # FLU/ENU-style, as the robot reports it
    wobble_rad: NonNegative = 0.02  # roll and pitch sway amplitude
    wobble_hz: NonNegative = 0.5
    override_timeout_s: Positive = 0.5  # FC: outputs fall to the disarmed value without override
    corrupt_every: Annotated[int, msgspec.Meta(ge=0)] = 0  # corrupt every n-th status CRC


# -- calibration ----------------------------------------------------------------------------

Direction = Annotated[int, msgspec.Meta(ge=-1, le=1)]


class JointCalibration(Config, frozen=True, kw_only=True):
    """One joint: q = direction * (ticks - zero_offset_ticks) * 2π/4096 / ratio."""

    zero_offset_ticks: int = 2048  # raw position when the joint is at q = 0 (URDF zero)
    direction: Direction = 1
    ratio: Positive = 1.0  # servo turns per joint turn (1: horn drives the joint)

    def __post_init__(self) -> None:
        if self.direction == 0:
            raise ValueError("direction must be +1 or -1")


class EscCalibration(Config, frozen=True, kw_only=True):
    """ESC command (PWM µs) vs rotor speed, measured on a thrust stand (all four units).

    ``table_speed_rad_s`` rises strictly with ``table_pwm_us``; a thrust of 0 sends
    ``pwm_stop_us`` (motor stopped), which is also the disarmed value.
    """

    pwm_stop_us: PwmUs = 1000
    table_pwm_us: tuple[PwmUs, ...] = (1100, 1940)
    table_speed_rad_s: tuple[NonNegative, ...] = (0.0, 733.04)

    def __post_init__(self) -> None:
        pwm, speed = self.table_pwm_us, self.table_speed_rad_s
        if len(pwm) != len(speed) or len(pwm) < 2:
            raise ValueError("esc table: pwm and speed need the same length, at least 2")
        if any(b <= a for a, b in pairwise(pwm)) or any(b <= a for a, b in pairwise(speed)):
            raise ValueError("esc table: pwm and speed must both rise strictly")
        if self.pwm_stop_us > pwm[0]:
            raise ValueError("esc table: pwm_stop_us must not exceed the first table entry")


class Calibration(Config, frozen=True, kw_only=True):
    """configs/robot/calibration.yaml: joints by name (shared.layout names), and the ESCs."""

    calibrated: bool = False  # False: placeholder values; the service will not enable torque
    note: str = ""  # who calibrated, when, how
    joints: dict[str, JointCalibration] = msgspec.field(
        default_factory=lambda: {name: JointCalibration() for name in JOINT_NAMES}
    )
    esc: EscCalibration = EscCalibration()

    def __post_init__(self) -> None:
        if sorted(self.joints) != sorted(JOINT_NAMES):
            missing = sorted(set(JOINT_NAMES) - set(self.joints))
            extra = sorted(set(self.joints) - set(JOINT_NAMES))
            raise ValueError(f"calibration joints: missing {missing}, unknown {extra}")

    def ordered(self) -> tuple[JointCalibration, ...]:
        """Per-joint calibration in layout order."""
        return tuple(self.joints[name] for name in JOINT_NAMES)


def load_calibration(path: Path) -> Calibration:
    """Read and validate a calibration file (raises ``msgspec.ValidationError``)."""
    with path.open() as f:
        return msgspec.convert(yaml_load(f), Calibration)


def dump_calibration(cal: Calibration) -> str:
    """YAML text of ``cal`` (joints in layout order), as ``thrustwalk calibrate`` writes it."""
    raw = msgspec.to_builtins(cal)
    raw["joints"] = {name: raw["joints"][name] for name in JOINT_NAMES}
    return yaml.safe_dump(raw, sort_keys=False, width=100, default_flow_style=None)


def placeholder_calibration() -> Calibration:
    """Nominal values (zero at mid-range, +1 directions), marked uncalibrated."""
    return Calibration()


class HardwareConfig(Config, frozen=True, kw_only=True):
    """Settings of the hardware service (configs/hardware/default.yaml)."""

    calibration: Calibration = msgspec.field(default_factory=placeholder_calibration)
    dry_run: bool = False  # read everything, compute everything, write nothing to a device
    emulate: bool = False  # start the emulators and talk to them (test bench, `up` demo)
    servo: ServoConfig = ServoConfig()
    fc: FlightControllerConfig = FlightControllerConfig()
    estimator: EstimatorConfig = EstimatorConfig()
    safety: HardwareSafetyConfig = HardwareSafetyConfig()
    emulator: EmulatorConfig = EmulatorConfig()
    realtime_max_lag_ticks: Annotated[int, msgspec.Meta(ge=1)] = 25  # then skip ahead, count
