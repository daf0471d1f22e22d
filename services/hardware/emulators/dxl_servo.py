"""One emulated X-series servo: a control table, its access rules, first-order dynamics.

With the torque on, the position follows the goal as a first-order lag (time constant
``tau_s``) whose speed is capped at ``speed_limit_ticks_s``; present velocity is that motion
and present current is proportional to the tracking error (no load, no gravity). A hardware
error (injected) turns the torque off and raises the alert bit until a REBOOT, as on the real
servo. Writes obey the real rules: read-only fields and, with the torque on, the EEPROM area
are refused with an Access error; a goal outside the position limits gets a Data Limit error.
"""

from __future__ import annotations

import math

from services.hardware import dxl_table as tbl

_READ_ONLY = frozenset(range(0, 7)) | {69, 70} | frozenset(range(120, tbl.TABLE_SIZE))
_TICKS_S_PER_VELOCITY_UNIT = 0.229 * 4096 / 60.0
_CURRENT_UNITS_PER_TICK_ERROR = 4.0


class ServoModel:
    """Control table + dynamics of one servo (see the module docstring)."""

    def __init__(
        self,
        dxl_id: int,
        model_number: int,
        position_ticks: int,
        tau_s: float,
        speed_limit_ticks_s: float,
    ) -> None:
        """A servo at rest at ``position_ticks`` with the factory defaults that matter."""
        self.id = dxl_id
        self.table = bytearray(tbl.TABLE_SIZE)
        self.tau_s = tau_s
        self.speed_limit = speed_limit_ticks_s
        self._set(tbl.MODEL_NUMBER, model_number)
        self._set(tbl.FIRMWARE_VERSION, 46)
        self._set(tbl.ID, dxl_id)
        self._set(tbl.RETURN_DELAY_TIME, 250)
        self._set(tbl.OPERATING_MODE, tbl.OPERATING_MODE_POSITION)
        self._set(tbl.CURRENT_LIMIT, 2047)
        self._set(tbl.VELOCITY_LIMIT, 167)
        self._set(tbl.MAX_POSITION_LIMIT, 4095)
        self._set(tbl.MIN_POSITION_LIMIT, 0)
        self._set(tbl.POSITION_P_GAIN, 800)
        self._set(tbl.PRESENT_INPUT_VOLTAGE, 120)
        self._set(tbl.PRESENT_TEMPERATURE, 30)
        self.position = float(position_ticks)
        self.velocity = 0.0
        self._set(tbl.GOAL_POSITION, position_ticks)
        self._publish()

    # -- table access ---------------------------------------------------------------------

    def _set(self, f: tbl.Field, value: int) -> None:
        self.table[f.address : f.address + f.size] = (value & ((1 << 8 * f.size) - 1)).to_bytes(
            f.size, "little"
        )

    def get(self, f: tbl.Field, signed: bool = False) -> int:
        """A field's value."""
        return int.from_bytes(self.table[f.address : f.address + f.size], "little", signed=signed)

    @property
    def torque_on(self) -> bool:
        """Torque Enable."""
        return self.table[tbl.TORQUE_ENABLE.address] == 1

    @property
    def hardware_error(self) -> int:
        """Hardware Error Status bits."""
        return self.table[tbl.HARDWARE_ERROR_STATUS.address]

    def error_byte(self, error: int = 0) -> int:
        """Status error byte: ``error`` plus the alert bit while a hardware error is set."""
        return error | (tbl.ERROR_ALERT if self.hardware_error else 0)

    def read(self, address: int, length: int) -> tuple[int, bytes]:
        """(error, data) for a READ of ``length`` bytes at ``address``."""
        if length <= 0 or address + length > tbl.TABLE_SIZE:
            return tbl.ERROR_ACCESS, b""
        return 0, bytes(self.table[address : address + length])

    def write(self, address: int, data: bytes) -> int:
        """Apply a WRITE; the status error number (0: done)."""
        end = address + len(data)
        if not data or end > tbl.TABLE_SIZE or _READ_ONLY & set(range(address, end)):
            return tbl.ERROR_ACCESS
        if address < tbl.EEPROM_END and self.torque_on:
            return tbl.ERROR_ACCESS
        new = self.table.copy()
        new[address:end] = data
        goal = tbl.GOAL_POSITION
        if address < goal.address + goal.size and end > goal.address:
            value = int.from_bytes(new[goal.address : goal.address + 4], "little", signed=True)
            lo, hi = self.get(tbl.MIN_POSITION_LIMIT), self.get(tbl.MAX_POSITION_LIMIT)
            if not lo <= value <= hi:
                return tbl.ERROR_DATA_LIMIT
        if new[tbl.TORQUE_ENABLE.address] > 1:
            return tbl.ERROR_DATA_RANGE
        if new[tbl.TORQUE_ENABLE.address] and self.hardware_error:
            return tbl.ERROR_RESULT_FAIL  # torque cannot come back before a reboot
        self.table[:] = new
        return 0

    # -- faults ---------------------------------------------------------------------------

    def set_hardware_error(self, bits: int) -> None:
        """Raise a hardware error (the servo's shutdown turns the torque off)."""
        self.table[tbl.HARDWARE_ERROR_STATUS.address] = bits
        if bits:
            self.table[tbl.TORQUE_ENABLE.address] = 0

    def reboot(self) -> None:
        """REBOOT: hardware error cleared, torque off, goal = present position."""
        self.table[tbl.HARDWARE_ERROR_STATUS.address] = 0
        self.table[tbl.TORQUE_ENABLE.address] = 0
        self._set(tbl.GOAL_POSITION, round(self.position))

    # -- dynamics -------------------------------------------------------------------------

    def advance(self, dt_s: float) -> None:
        """Move for ``dt_s`` seconds and update the present-value fields."""
        if dt_s <= 0.0:
            return
        if self.torque_on:
            goal = self.get(tbl.GOAL_POSITION, signed=True)
            step = (goal - self.position) * (1.0 - math.exp(-dt_s / self.tau_s))
            cap = self.speed_limit * dt_s
            step = max(-cap, min(cap, step))
            self.position += step
            self.velocity = step / dt_s
        else:
            self.velocity = 0.0
        self._publish()

    def _publish(self) -> None:
        goal = self.get(tbl.GOAL_POSITION, signed=True)
        error = goal - self.position if self.torque_on else 0.0
        limit = self.get(tbl.CURRENT_LIMIT)
        current = max(-limit, min(limit, round(error * _CURRENT_UNITS_PER_TICK_ERROR)))
        self._set(tbl.PRESENT_POSITION, round(self.position))
        self._set(tbl.PRESENT_VELOCITY, round(self.velocity / _TICKS_S_PER_VELOCITY_UNIT))
        self._set(tbl.PRESENT_CURRENT, current)
