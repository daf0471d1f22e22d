"""Dynamixel X series control table (Protocol 2.0) and status bits: one definition.

Addresses and sizes are the e-Manual's for the XH540 / XM540 family; the driver and the
emulator both read them from here. EEPROM fields (address < 64) can only be written with the
torque off.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final


@dataclass(frozen=True)
class Field:
    """One control-table entry."""

    address: int
    size: int


MODEL_NUMBER: Final = Field(0, 2)
FIRMWARE_VERSION: Final = Field(6, 1)
ID: Final = Field(7, 1)
RETURN_DELAY_TIME: Final = Field(9, 1)  # units of 2 µs
OPERATING_MODE: Final = Field(11, 1)
CURRENT_LIMIT: Final = Field(38, 2)
VELOCITY_LIMIT: Final = Field(44, 4)
MAX_POSITION_LIMIT: Final = Field(48, 4)
MIN_POSITION_LIMIT: Final = Field(52, 4)
SHUTDOWN: Final = Field(63, 1)
TORQUE_ENABLE: Final = Field(64, 1)
HARDWARE_ERROR_STATUS: Final = Field(70, 1)
POSITION_D_GAIN: Final = Field(80, 2)
POSITION_I_GAIN: Final = Field(82, 2)
POSITION_P_GAIN: Final = Field(84, 2)
PROFILE_ACCELERATION: Final = Field(108, 4)
PROFILE_VELOCITY: Final = Field(112, 4)
GOAL_POSITION: Final = Field(116, 4)
PRESENT_CURRENT: Final = Field(126, 2)
PRESENT_VELOCITY: Final = Field(128, 4)
PRESENT_POSITION: Final = Field(132, 4)
PRESENT_INPUT_VOLTAGE: Final = Field(144, 2)  # 0.1 V
PRESENT_TEMPERATURE: Final = Field(146, 1)  # °C

EEPROM_END: Final = 64
TABLE_SIZE: Final = 256

#: The block read every tick: current, velocity, position (contiguous, 10 bytes).
STATE_BLOCK: Final = Field(PRESENT_CURRENT.address, 10)

OPERATING_MODE_POSITION: Final = 3

# Status packet error byte: bit 7 = hardware alert (read HARDWARE_ERROR_STATUS), low 7 bits =
# the instruction's processing error number.
ERROR_ALERT: Final = 0x80
ERROR_RESULT_FAIL: Final = 0x01
ERROR_INSTRUCTION: Final = 0x02
ERROR_CRC: Final = 0x03
ERROR_DATA_RANGE: Final = 0x04
ERROR_DATA_LENGTH: Final = 0x05
ERROR_DATA_LIMIT: Final = 0x06
ERROR_ACCESS: Final = 0x07

# HARDWARE_ERROR_STATUS bits.
HW_INPUT_VOLTAGE: Final = 0x01
HW_OVERHEATING: Final = 0x04
HW_MOTOR_ENCODER: Final = 0x08
HW_ELECTRICAL_SHOCK: Final = 0x10
HW_OVERLOAD: Final = 0x20

HW_ERROR_NAMES: Final = {
    HW_INPUT_VOLTAGE: "input voltage",
    HW_OVERHEATING: "overheating",
    HW_MOTOR_ENCODER: "motor encoder",
    HW_ELECTRICAL_SHOCK: "electrical shock",
    HW_OVERLOAD: "overload",
}


def describe_hardware_error(bits: int) -> str:
    """Human-readable list of the set HARDWARE_ERROR_STATUS bits."""
    names = [name for bit, name in HW_ERROR_NAMES.items() if bits & bit]
    return ", ".join(names) if names else f"0x{bits:02x}"
