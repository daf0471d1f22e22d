"""The 12 joint servos over dynamixel-sdk (Protocol 2.0): :class:`ServoDriver` is a ServoBus.

Start-up (:meth:`ServoDriver.connect`): open every bus, ping every ID and check its model
number, then (unless ``write=False``, the dry run) configure: operating mode position, return
delay, position limits from the soft joint limits (EEPROM: written only when they differ, with
the torque off only then), P/I/D gains, and goal = present position so that enabling the torque
does not move anything.

Every tick: one group sync read of the 10-byte block current / velocity / position per bus
(the instruction goes out on every bus before any reply is awaited, so buses answer in
parallel), then one group sync write of the goal positions. A reply that times out or fails its
CRC is counted for that joint and the joint keeps its last reading; a reply with the alert bit
makes the driver read that servo's Hardware Error Status (at most every ``_HW_POLL_TICKS``).
"""

from __future__ import annotations

import logging
import struct
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from dynamixel_sdk import COMM_RX_TIMEOUT, COMM_SUCCESS

from services.hardware import dxl_table as tbl
from services.hardware.dxl_line import IO_ERRORS, DxlLine
from services.hardware.dxl_port import PacedPortHandler
from services.hardware.dxl_protocol import StuffingSafePacketHandler
from services.hardware.interfaces import DeviceError, FloatArray, IntArray, JointReading
from services.hardware.units import POSITION_MAX_TICKS, JointMap
from shared.config.hardware import ServoConfig
from shared.layout import JOINT_NAMES, JOINTS_PER_LEG, N_JOINTS

log = logging.getLogger(__name__)
_HW_POLL_TICKS = 50
_KNEE = JOINTS_PER_LEG.index("knee")


@dataclass
class _JointCounters:
    timeouts: int = 0
    corrupt: int = 0
    status_errors: int = 0
    last_ok_s: float = field(default=-float("inf"))


class ServoDriver:
    """Dynamixel servos on one or more buses (see the module docstring)."""

    def __init__(
        self,
        cfg: ServoConfig,
        ports: list[str],
        joint_map: JointMap,
        limits_rad: tuple[FloatArray, FloatArray],
        *,
        write: bool = True,
        reply_margin_ms: float | None = None,
    ) -> None:
        """``ports``: the device per ``cfg.buses`` entry; ``limits_rad``: (lower, upper).

        ``reply_margin_ms`` overrides ``cfg.reply_margin_ms`` (emulated servos answer through
        the OS scheduler, not a wire).
        """
        self.cfg = cfg
        self.map = joint_map
        self.write_enabled = write
        self.ph = StuffingSafePacketHandler()
        index = {name: i for i, name in enumerate(JOINT_NAMES)}
        margin = cfg.reply_margin_ms if reply_margin_ms is None else reply_margin_ms
        self._buses = [
            DxlLine(
                port=PacedPortHandler(port, cfg.usb_latency_ms, margin),
                ph=self.ph,
                baudrate=bus.baudrate,
                ids=[cfg.ids[index[j]] for j in bus.joints],
                joints=[index[j] for j in bus.joints],
            )
            for bus, port in zip(cfg.buses, ports, strict=True)
        ]
        lo = _inward(joint_map, limits_rad[0], limits_rad[1])
        hi = _inward(joint_map, limits_rad[1], limits_rad[0])
        self.min_ticks, self.max_ticks = np.minimum(lo, hi), np.maximum(lo, hi)
        if (self.min_ticks < 0).any() or (self.max_ticks > POSITION_MAX_TICKS).any():
            bad = [JOINT_NAMES[i] for i in np.flatnonzero((lo < 0) | (hi > POSITION_MAX_TICKS))]
            bad += [JOINT_NAMES[i] for i in np.flatnonzero((hi < 0) | (lo > POSITION_MAX_TICKS))]
            raise DeviceError(
                f"joint range outside the encoder's single turn (0..4095 pulses) for "
                f"{sorted(set(bad))}: re-mount the horn or recalibrate (docs/hardware.md)"
            )
        self._raw = np.zeros((3, N_JOINTS), dtype=np.int64)  # current, velocity, position
        self._raw[2] = joint_map.zero_ticks
        self._hw_error = np.zeros(N_JOINTS, dtype=np.int64)
        self._alert = np.zeros(N_JOINTS, dtype=bool)
        self._counters = [_JointCounters() for _ in range(N_JOINTS)]
        self._next_hw_poll = 0
        self.suppressed_writes = 0

    # -- start-up -------------------------------------------------------------------------

    def connect(self) -> None:
        """Open the ports, ping and check every servo, configure (unless dry run)."""
        for bus in self._buses:
            bus.open(self.cfg.model_number)
        if self.write_enabled:
            self._configure()
        log.info("servos: %d found on %d bus(es)", N_JOINTS, len(self._buses))

    def _configure(self) -> None:
        eeprom: dict[tbl.Field, Callable[[int], int]] = {
            tbl.OPERATING_MODE: lambda _j: tbl.OPERATING_MODE_POSITION,
            tbl.RETURN_DELAY_TIME: lambda _j: self.cfg.return_delay_time_us // 2,
            tbl.MIN_POSITION_LIMIT: lambda j: int(self.min_ticks[j]),
            tbl.MAX_POSITION_LIMIT: lambda j: int(self.max_ticks[j]),
        }
        c = self.cfg
        gains = {
            tbl.POSITION_P_GAIN: (c.hip_p_gain, c.knee_p_gain),
            tbl.POSITION_I_GAIN: (c.hip_i_gain, c.knee_i_gain),
            tbl.POSITION_D_GAIN: (c.hip_d_gain, c.knee_d_gain),
        }
        for bus in self._buses:
            for sid, j in zip(bus.ids, bus.joints, strict=True):
                stale = [f for f, want in eeprom.items() if bus.read_field(sid, f) != want(j)]
                if stale:
                    self._write(bus, sid, tbl.TORQUE_ENABLE, 0)
                    for f in stale:
                        self._write(bus, sid, f, eeprom[f](j))
                knee = j % len(JOINTS_PER_LEG) == _KNEE
                for f, (hip, kn) in gains.items():
                    self._write(bus, sid, f, kn if knee else hip)
                self._write(bus, sid, tbl.GOAL_POSITION, bus.read_field(sid, tbl.PRESENT_POSITION))

    def _write(self, bus: DxlLine, sid: int, f: tbl.Field, value: int) -> None:
        if self.write_enabled:
            bus.write_field(sid, f, value)
        else:
            self.suppressed_writes += 1

    # -- every tick -----------------------------------------------------------------------

    def read(self) -> JointReading:
        """Sync read all buses (module docstring); failed joints keep their last values."""
        t0 = time.monotonic()
        fresh = np.zeros(N_JOINTS, dtype=bool)
        live = [bus for bus in self._buses if bus.usable()]
        for bus in live:
            assert bus.reader is not None, "connect() first"
            try:
                if bus.reader.txPacket() != COMM_SUCCESS:
                    bus.port.is_using = False
            except IO_ERRORS as exc:
                bus.failed(exc)
        for bus in live:
            try:
                for sid, j in zip(bus.ids, bus.joints, strict=True):
                    data, result, err = self.ph.readRx(bus.port, sid, tbl.STATE_BLOCK.size)
                    self._take(j, data, result, err, fresh)
            except IO_ERRORS as exc:
                bus.failed(exc)
        now = time.monotonic()
        for ok in np.flatnonzero(fresh):
            self._counters[ok].last_ok_s = now
        self._next_hw_poll -= 1
        if self._alert.any() and self._next_hw_poll <= 0:
            self._poll_hardware_errors()
            self._next_hw_poll = _HW_POLL_TICKS
        current, velocity, position = self._raw
        return JointReading(
            position_rad=self.map.position_rad(position),
            velocity_rad_s=self.map.velocity_rad_s(velocity),
            torque_nm=self.map.torque_nm(current),
            fresh=fresh,
            age_s=np.array([now - c.last_ok_s for c in self._counters]),
            hw_error=self._hw_error.copy(),
            bus_time_s=now - t0,
        )

    def _take(self, j: int, data: list[int], result: int, err: int, fresh: np.ndarray) -> None:
        counters = self._counters[j]
        if result == COMM_RX_TIMEOUT:
            counters.timeouts += 1
            return
        if result != COMM_SUCCESS or len(data) != tbl.STATE_BLOCK.size:
            counters.corrupt += 1  # CRC mismatch or a truncated packet
            return
        if err & ~tbl.ERROR_ALERT:
            counters.status_errors += 1
        alert = bool(err & tbl.ERROR_ALERT)
        if alert and not self._alert[j]:
            self._next_hw_poll = 0  # read the Hardware Error Status right away
        self._alert[j] = alert
        if not alert:
            self._hw_error[j] = 0
        self._raw[:, j] = struct.unpack("<hii", bytes(data))
        fresh[j] = True

    def _poll_hardware_errors(self) -> None:
        for bus in self._buses:
            for sid, j in zip(bus.ids, bus.joints, strict=True):
                if self._alert[j]:
                    value, result, _err = self.ph.read1ByteTxRx(
                        bus.port, sid, tbl.HARDWARE_ERROR_STATUS.address
                    )
                    if result == COMM_SUCCESS:
                        if value and value != self._hw_error[j]:
                            log.error(
                                "%s: hardware error: %s",
                                JOINT_NAMES[j],
                                tbl.describe_hardware_error(int(value)),
                            )
                        self._hw_error[j] = int(value)

    @property
    def last_ticks(self) -> IntArray:
        """Raw Present Position of the last good reading of each joint (calibration tools)."""
        return np.array(self._raw[2])

    def write(self, goal_rad: FloatArray) -> FloatArray:
        """Sync write goal positions, clipped to the configured position limits."""
        ticks: IntArray = np.clip(self.map.position_ticks(goal_rad), self.min_ticks, self.max_ticks)
        for bus in self._buses:
            assert bus.writer is not None, "connect() first"
            bus.writer.clearParam()
            for sid, j in zip(bus.ids, bus.joints, strict=True):
                bus.writer.addParam(sid, list(int(ticks[j]).to_bytes(4, "little")))
            if not self.write_enabled:
                self.suppressed_writes += 1
            elif bus.usable():
                try:
                    bus.writer.txPacket()
                except IO_ERRORS as exc:
                    bus.failed(exc)
        return self.map.position_rad(ticks)

    def set_torque(self, enabled: bool) -> None:
        """Torque on or off, servo by servo (each write is acknowledged)."""
        for bus in self._buses:
            for sid in bus.ids:
                self._write(bus, sid, tbl.TORQUE_ENABLE, int(enabled))

    # -- health and shutdown --------------------------------------------------------------

    def gauges(self) -> dict[str, float]:
        """``servo.<joint>.{timeouts,corrupt,status_errors,hw_error}`` and write suppression."""
        out: dict[str, float] = {
            "servo.suppressed_writes": float(self.suppressed_writes),
            "servo.io_errors": float(sum(b.io_errors for b in self._buses)),
        }
        for j, (name, c) in enumerate(zip(JOINT_NAMES, self._counters, strict=True)):
            out[f"servo.{name}.timeouts"] = float(c.timeouts)
            out[f"servo.{name}.corrupt"] = float(c.corrupt)
            out[f"servo.{name}.status_errors"] = float(c.status_errors)
            out[f"servo.{name}.hw_error"] = float(self._hw_error[j])
        return out

    def close(self) -> None:
        """Close every port that was opened."""
        for bus in self._buses:
            bus.close()


def _inward(jm: JointMap, limit_rad: FloatArray, other_rad: FloatArray) -> IntArray:
    """Pulses of ``limit_rad``, rounded towards ``other_rad`` (never outside the limit)."""
    ticks = jm.position_ticks(limit_rad)
    step = np.sign(jm.position_ticks(other_rad) - ticks).astype(np.int64)
    outside = np.sign(jm.position_rad(ticks) - limit_rad) == -np.sign(other_rad - limit_rad)
    return np.where(outside & (jm.position_rad(ticks) != limit_rad), ticks + step, ticks)
