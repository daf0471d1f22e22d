"""One Dynamixel serial line (one adapter): its port, its servos, configuration transactions.

:class:`DxlLine` wraps dynamixel-sdk for the transactions that happen at start-up and shutdown
(ping with the model check, single-field reads and writes, retried: a lost status is retried,
writes being idempotent) and owns the line's group sync read / write. An I/O error (the adapter
unplugged) marks the line broken: its joints go stale and the port is reopened every
``REOPEN_S`` until it works again.
"""

from __future__ import annotations

import logging
import termios
import time
from dataclasses import dataclass, field

from dynamixel_sdk import COMM_SUCCESS, GroupSyncRead, GroupSyncWrite, Protocol2PacketHandler

from services.hardware import dxl_table as tbl
from services.hardware.dxl_port import PacedPortHandler
from services.hardware.interfaces import DeviceError
from shared.layout import JOINT_NAMES

log = logging.getLogger(__name__)
IO_ERRORS = (OSError, termios.error)  # pyserial raises both when an adapter goes away
REOPEN_S = 1.0
RETRIES = 10  # configuration reads, writes and pings (not the per-tick sync read / write)


@dataclass
class DxlLine:
    """A serial line, the IDs on it and their joint indices (layout order)."""

    port: PacedPortHandler
    ph: Protocol2PacketHandler
    baudrate: int
    ids: list[int]
    joints: list[int]
    reader: GroupSyncRead | None = None
    writer: GroupSyncWrite | None = None
    broken_since: float | None = None  # monotonic time of the last I/O error
    io_errors: int = field(default=0)

    @property
    def name(self) -> str:
        """The device path."""
        return str(self.port.port_name)

    def open(self, model_number: int) -> None:
        """Open the port, ping every servo, check its model, set up the group transfers."""
        if not self.port.setBaudRate(self.baudrate):
            raise DeviceError(f"{self.name}: cannot open at {self.baudrate} baud")
        for sid, j in zip(self.ids, self.joints, strict=True):
            for _ in range(RETRIES):
                model, result, _err = self.ph.ping(self.port, sid)
                if result == COMM_SUCCESS:
                    break
            if result != COMM_SUCCESS:
                raise DeviceError(
                    f"{JOINT_NAMES[j]} (id {sid}) on {self.name}: no answer to ping "
                    f"({self.ph.getTxRxResult(result)})"
                )
            if model != model_number:
                raise DeviceError(
                    f"{JOINT_NAMES[j]} (id {sid}): model number {model}, expected "
                    f"{model_number} (servo.model_number)"
                )
        self.reader = GroupSyncRead(
            self.port, self.ph, tbl.STATE_BLOCK.address, tbl.STATE_BLOCK.size
        )
        for sid in self.ids:
            self.reader.addParam(sid)
        self.writer = GroupSyncWrite(self.port, self.ph, tbl.GOAL_POSITION.address, 4)

    def read_field(self, sid: int, f: tbl.Field) -> int:
        """One control-table field of servo ``sid`` (DeviceError after the retries)."""
        fn = {1: self.ph.read1ByteTxRx, 2: self.ph.read2ByteTxRx, 4: self.ph.read4ByteTxRx}
        for _ in range(RETRIES):
            value, result, err = fn[f.size](self.port, sid, f.address)
            if result == COMM_SUCCESS:
                break
        if result != COMM_SUCCESS or err & ~tbl.ERROR_ALERT:
            raise DeviceError(f"id {sid}: reading address {f.address} failed ({result}, {err})")
        return int(value)

    def write_field(self, sid: int, f: tbl.Field, value: int) -> None:
        """Write one field and check the servo's status (DeviceError after the retries)."""
        fn = {1: self.ph.write1ByteTxRx, 2: self.ph.write2ByteTxRx, 4: self.ph.write4ByteTxRx}
        raw = value & ((1 << (8 * f.size)) - 1)
        for _ in range(RETRIES):
            result, err = fn[f.size](self.port, sid, f.address, raw)
            if result == COMM_SUCCESS:
                break
        if result != COMM_SUCCESS or err & ~tbl.ERROR_ALERT:
            raise DeviceError(
                f"id {sid}: writing {value} to address {f.address} failed "
                f"({self.ph.getTxRxResult(result)}, {self.ph.getRxPacketError(err)})"
            )

    def failed(self, err: Exception) -> None:
        """The port raised: its joints go stale; :meth:`usable` reopens it later."""
        self.io_errors += 1
        if self.broken_since is None:
            log.error("%s: %s; its joints are stale until it reopens", self.name, err)
            self.broken_since = time.monotonic()
        self.port.is_using = False

    def usable(self) -> bool:
        """True unless the port failed; a failed port is reopened every ``REOPEN_S``."""
        if self.broken_since is None:
            return True
        if time.monotonic() - self.broken_since < REOPEN_S:
            return False
        self.broken_since = time.monotonic()
        try:
            if self.port.is_open:
                self.port.closePort()
            ok = bool(self.port.setBaudRate(self.baudrate))
        except IO_ERRORS:
            return False
        if ok:
            log.warning("%s: reopened", self.name)
            self.broken_since = None
        return ok

    def close(self) -> None:
        """Close the port if it is open."""
        if self.port.is_open:
            self.port.closePort()
