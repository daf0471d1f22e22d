"""dynamixel-sdk's PortHandler with a configurable reply timeout and no busy waiting.

The SDK's stock PortHandler (4.1.0) times a reply out after 2 x 16 ms + 2 ms (its hard-coded
FTDI latency) and polls the serial port in a tight loop while it waits. At a 500 Hz control
rate both matter: one silent servo would cost 34 ms, and the polling would eat a CPU core.
This subclass waits in ``select`` until bytes arrive or the packet deadline passes, takes the
latency from config, and times with the monotonic clock.
"""

from __future__ import annotations

import select
import time

from dynamixel_sdk import PortHandler


class PacedPortHandler(PortHandler):  # type: ignore[misc]  # untyped SDK base class
    """A serial port for the packet handler, timing out after ``tx + 2 * latency + margin``."""

    def __init__(self, port_name: str, latency_ms: float, margin_ms: float = 1.0) -> None:
        """``latency_ms``: the adapter's latency timer; ``margin_ms``: the servos' turnaround."""
        super().__init__(port_name)
        self.latency_ms = latency_ms
        self.margin_ms = margin_ms

    def getCurrentTime(self) -> float:  # noqa: N802 (SDK method name)
        """Milliseconds on the monotonic clock (the SDK uses the wall clock)."""
        return time.monotonic() * 1000.0

    def setPacketTimeout(self, packet_length: int) -> None:  # noqa: N802
        """Deadline for a reply of ``packet_length`` bytes from now."""
        self.packet_start_time = self.getCurrentTime()
        self.packet_timeout = (
            self.tx_time_per_byte * packet_length + 2.0 * self.latency_ms + self.margin_ms
        )

    def readPort(self, length: int) -> bytes:  # noqa: N802
        """Up to ``length`` bytes; waits (without spinning) for the first until the deadline."""
        if self.ser.in_waiting == 0:
            remaining_ms = self.packet_timeout - (self.getCurrentTime() - self.packet_start_time)
            if remaining_ms > 0.0:
                select.select([self.ser.fileno()], [], [], remaining_ms / 1000.0)
        data: bytes = self.ser.read(length)
        return data
