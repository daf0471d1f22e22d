"""dynamixel-sdk's Protocol 2.0 packet handler with byte unstuffing that is correct.

The SDK (4.1.0) removes the stuffing byte of a received status packet in place, and while it
shifts the packet left it tests for ``FF FF FD FD`` on bytes it has already shifted. After one
real stuffing earlier in the packet, a later ``FF FD FD`` then reads as stuffed: one ``FD`` of
the servo's data is dropped and LEN shrinks, after the CRC was checked, so the reading is
silently wrong (a hypothesis test found ``FF FF FD FF FD FD``). This subclass tests on the
bytes as received. Everything else is the SDK's.
"""

from __future__ import annotations

from dynamixel_sdk import Protocol2PacketHandler

_LEN_L, _LEN_H, _INSTRUCTION = 5, 6, 7  # Protocol 2.0 header: FF FF FD 00 ID LEN_L LEN_H INST


class StuffingSafePacketHandler(Protocol2PacketHandler):  # type: ignore[misc]  # untyped SDK
    """Protocol 2.0 with :meth:`removeStuffing` testing the bytes as received."""

    def removeStuffing(self, packet: list[int]) -> list[int]:  # noqa: N802 (SDK method name)
        """``packet`` (header, stuffed INST..params, CRC) with each ``FF FF FD FD`` -> ``FF FF FD``
        and LEN reduced by the bytes removed; the CRC (over the stuffed bytes) is kept."""
        length_in = packet[_LEN_L] | (packet[_LEN_H] << 8)
        end = _INSTRUCTION + length_in - 2  # the CRC's first byte
        body = [
            packet[i]
            for i in range(_INSTRUCTION, end)
            if not (
                packet[i] == 0xFD
                and packet[i - 1] == 0xFD
                and packet[i - 2] == 0xFF
                and packet[i - 3] == 0xFF
            )
        ]
        length_out = length_in - (end - _INSTRUCTION - len(body))
        header = [*packet[:_LEN_L], length_out & 0xFF, length_out >> 8]
        return [*header, *body, *packet[end : end + 2]]
