"""Every unit conversion between the devices and the bus, in one place (and its inverses).

Dynamixel X series (Protocol 2.0 control table, e-Manual):

* Present/Goal Position: 4096 pulses per revolution, unsigned in position mode.
* Present Velocity: signed 32-bit, 0.229 rev/min per unit.
* Present Current: signed 16-bit, 2.69 mA per unit; torque = K_t * current (linear model
  through the datasheet's stall point; the real curve bends at high load).

A joint's calibration (:class:`shared.config.hardware.JointCalibration`) maps servo units to
joint units: ``q = direction * (ticks - zero_offset_ticks) * 2π/4096 / ratio``; joint speed
divides by ``ratio`` the same way and joint torque multiplies by it.

ESCs (:class:`EscMap`): thrust f = c_f v² is inverted to the rotor speed v, and v to the ESC
command (PWM µs) by piecewise-linear interpolation of the calibration table. A thrust of 0 sends
``pwm_stop_us``. Every function here takes and returns numpy arrays; the inverse of each is
next to it (the emulators use the inverses, the round-trip tests use both).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from shared.config.hardware import Calibration, EscCalibration
from shared.config.robot import ThrusterParams

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

TICKS_PER_REV = 4096
RAD_PER_TICK = 2.0 * math.pi / TICKS_PER_REV
RAD_S_PER_VELOCITY_UNIT = 0.229 * 2.0 * math.pi / 60.0
AMPERE_PER_CURRENT_UNIT = 2.69e-3
POSITION_MAX_TICKS = TICKS_PER_REV - 1  # position mode: 0 .. 4095, one turn


def to_signed(raw: npt.ArrayLike, bits: int) -> IntArray:
    """Two's-complement reading of unsigned register values (the SDK returns unsigned)."""
    value = np.asarray(raw, dtype=np.int64) & ((1 << bits) - 1)
    return np.where(value >= 1 << (bits - 1), value - (1 << bits), value)


def to_unsigned(value: npt.ArrayLike, bits: int) -> IntArray:
    """Register bytes' unsigned value of signed ``value`` (inverse of :func:`to_signed`)."""
    return np.asarray(value, dtype=np.int64) & ((1 << bits) - 1)


@dataclass(frozen=True)
class JointMap:
    """Calibrated conversions for the 12 joints, layout order (vectorised)."""

    zero_ticks: IntArray
    direction: FloatArray
    ratio: FloatArray
    torque_constant_nm_per_a: float

    @classmethod
    def from_calibration(cls, cal: Calibration, torque_constant_nm_per_a: float) -> JointMap:
        """From a calibration file's joints and the servo model's torque constant."""
        joints = cal.ordered()
        return cls(
            zero_ticks=np.array([j.zero_offset_ticks for j in joints], dtype=np.int64),
            direction=np.array([float(j.direction) for j in joints]),
            ratio=np.array([j.ratio for j in joints]),
            torque_constant_nm_per_a=torque_constant_nm_per_a,
        )

    # position -------------------------------------------------------------------------------

    def position_rad(self, ticks: npt.ArrayLike) -> FloatArray:
        """Joint angles from Present Position pulses."""
        delta = np.asarray(ticks, dtype=np.int64) - self.zero_ticks
        return np.asarray(self.direction * delta * RAD_PER_TICK / self.ratio, dtype=np.float64)

    def position_ticks(self, q_rad: npt.ArrayLike) -> IntArray:
        """Goal Position pulses for joint angles (rounded to the nearest pulse)."""
        motor = self.direction * np.asarray(q_rad, dtype=np.float64) * self.ratio / RAD_PER_TICK
        return np.rint(motor).astype(np.int64) + self.zero_ticks

    def tick_resolution_rad(self) -> FloatArray:
        """Joint angle of one pulse, per joint."""
        return np.asarray(RAD_PER_TICK / self.ratio, dtype=np.float64)

    # velocity -------------------------------------------------------------------------------

    def velocity_rad_s(self, raw: npt.ArrayLike) -> FloatArray:
        """Joint speeds from Present Velocity register values (unsigned 32-bit)."""
        units = to_signed(raw, 32)
        return np.asarray(
            self.direction * units * RAD_S_PER_VELOCITY_UNIT / self.ratio, dtype=np.float64
        )

    def velocity_raw(self, qd_rad_s: npt.ArrayLike) -> IntArray:
        """Present Velocity register values for joint speeds (inverse; emulator)."""
        units = self.direction * np.asarray(qd_rad_s) * self.ratio / RAD_S_PER_VELOCITY_UNIT
        return to_unsigned(np.rint(units).astype(np.int64), 32)

    # current / torque -----------------------------------------------------------------------

    def torque_nm(self, raw: npt.ArrayLike) -> FloatArray:
        """Joint torques from Present Current register values (unsigned 16-bit)."""
        amps = to_signed(raw, 16) * AMPERE_PER_CURRENT_UNIT
        return np.asarray(
            self.direction * amps * self.torque_constant_nm_per_a * self.ratio, dtype=np.float64
        )

    def current_raw(self, tau_nm: npt.ArrayLike) -> IntArray:
        """Present Current register values for joint torques (inverse; emulator)."""
        amps = self.direction * np.asarray(tau_nm) / (self.torque_constant_nm_per_a * self.ratio)
        return to_unsigned(np.rint(amps / AMPERE_PER_CURRENT_UNIT).astype(np.int64), 16)


class EscMap:
    """Thrust <-> rotor speed <-> ESC command (PWM µs), from the ESC calibration table."""

    def __init__(self, esc: EscCalibration, thruster: ThrusterParams) -> None:
        """The table and the thrust model f = c_f v²."""
        self.stop_us = esc.pwm_stop_us
        self._pwm = np.asarray(esc.table_pwm_us, dtype=np.float64)
        self._speed = np.asarray(esc.table_speed_rad_s, dtype=np.float64)
        self.c_f = thruster.c_f_n_s2_per_rad2
        self.v_max_rad_s = min(thruster.v_max_rad_s, float(self._speed[-1]))
        self.f_max_n = self.c_f * self.v_max_rad_s**2

    def pwm_for_speed(self, v_rad_s: npt.ArrayLike) -> IntArray:
        """ESC command for rotor speeds (0 or less: stop; above the table: its last entry)."""
        v = np.asarray(v_rad_s, dtype=np.float64)
        pwm = np.rint(np.interp(v, self._speed, self._pwm)).astype(np.int64)
        return np.where(v > 0.0, pwm, self.stop_us)

    def speed_for_pwm(self, pwm_us: npt.ArrayLike) -> FloatArray:
        """Rotor speed an ESC command gives (below the table's first entry: 0)."""
        pwm = np.asarray(pwm_us, dtype=np.float64)
        v = np.interp(pwm, self._pwm, self._speed)
        return np.asarray(np.where(pwm >= self._pwm[0], v, 0.0), dtype=np.float64)

    def speed_for_thrust(self, f_n: npt.ArrayLike) -> FloatArray:
        """v = sqrt(f / c_f), thrust clipped to [0, f_max]."""
        f = np.clip(np.asarray(f_n, dtype=np.float64), 0.0, self.f_max_n)
        return np.asarray(np.sqrt(f / self.c_f), dtype=np.float64)

    def thrust_for_speed(self, v_rad_s: npt.ArrayLike) -> FloatArray:
        """f = c_f v² (inverse of :meth:`speed_for_thrust`)."""
        v = np.asarray(v_rad_s, dtype=np.float64)
        return np.asarray(self.c_f * v * v, dtype=np.float64)

    def pwm_for_thrust(self, f_n: npt.ArrayLike) -> IntArray:
        """ESC command for thrusts: f -> v -> PWM."""
        f = np.asarray(f_n, dtype=np.float64)
        return np.where(f > 0.0, self.pwm_for_speed(self.speed_for_thrust(f)), self.stop_us)

    def thrust_for_pwm(self, pwm_us: npt.ArrayLike) -> FloatArray:
        """Thrust an ESC command gives: PWM -> v -> f."""
        return self.thrust_for_speed(self.speed_for_pwm(pwm_us))
