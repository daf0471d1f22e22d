"""The hardware edge: what the plant loop needs from the servos and the flight controller.

:class:`ServoBus` and :class:`FlightController` are the only seams between the pure control
loop and the devices. The drivers (``servo_driver``, ``fc_driver``) implement them over
dynamixel-sdk and pymavlink; tests implement them by hand. Following lerobot's contract, every
command method returns what was actually sent after the driver's own clipping and quantisation.
All arrays are in layout order (12 joints, 4 props).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]


class DeviceError(RuntimeError):
    """A device is missing, of the wrong model, or refused its configuration."""


@dataclass(frozen=True)
class JointReading:
    """One sync read of every servo, in joint units (calibration applied).

    Attributes:
        position_rad, velocity_rad_s, torque_nm: (12,) the latest GOOD values (a joint that
            failed this tick keeps its previous reading; ``fresh`` says which).
        fresh: (12,) read successfully this tick.
        age_s: (12,) seconds since each joint's last good reading (inf before the first).
        hw_error: (12,) Hardware Error Status bits (0: none).
        bus_time_s: wall time the read took.
    """

    position_rad: FloatArray
    velocity_rad_s: FloatArray
    torque_nm: FloatArray
    fresh: BoolArray
    age_s: FloatArray
    hw_error: IntArray
    bus_time_s: float


class ServoBus(Protocol):
    """The 12 joint servos (one or more serial lines)."""

    def read(self) -> JointReading:
        """Read position, velocity and current of every servo."""
        ...

    def write(self, goal_rad: FloatArray) -> FloatArray:
        """Send goal positions; returns the goals sent (clipped to the servo limits, quantised)."""
        ...

    def set_torque(self, enabled: bool) -> None:
        """Enable or disable the torque of every servo."""
        ...

    def gauges(self) -> dict[str, float]:
        """Per-joint counters (timeouts, corrupt replies, status errors) for Health."""
        ...

    def close(self) -> None:
        """Close the serial ports (torque is left as it is)."""
        ...


@dataclass(frozen=True)
class FcSnapshot:
    """What the flight controller last said, in ITS frames (NED / FRD, see ``frames``).

    Attributes:
        heartbeat_age_s, attitude_age_s, imu_age_s, outputs_age_s: since the last message of
            each kind (inf before the first).
        rpy_rad, rates_rad_s: ATTITUDE angles and body rates.
        acc_m_s2: SCALED_IMU specific force (FRD), or None before the first.
        armed: the heartbeat's MAV_MODE_FLAG_SAFETY_ARMED.
        outputs_us: SERVO_OUTPUT_RAW on the ESC channels (4,), or None before the first.
    """

    heartbeat_age_s: float
    attitude_age_s: float
    imu_age_s: float
    outputs_age_s: float
    rpy_rad: FloatArray
    rates_rad_s: FloatArray
    acc_m_s2: FloatArray | None
    armed: bool
    outputs_us: IntArray | None


class FlightController(Protocol):
    """IMU and ESC outputs through a MAVLink flight controller."""

    def snapshot(self) -> FcSnapshot:
        """The latest state (non-blocking)."""
        ...

    def arm(self) -> tuple[bool, str]:
        """Arm and wait for the FC to confirm; (armed, reason if not)."""
        ...

    def disarm(self) -> None:
        """Zero the outputs and command a disarm now (does not wait for the answer)."""
        ...

    def send_outputs(self, pwm_us: IntArray) -> IntArray:
        """Command the ESCs (rate limited by the driver); returns the command in force."""
        ...

    def gauges(self) -> dict[str, float]:
        """Link counters for Health."""
        ...

    def close(self) -> None:
        """Stop the receiver and close the link."""
        ...
