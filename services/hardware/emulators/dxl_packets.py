"""Dynamixel Protocol 2.0 framing, written from the protocol description (not from the SDK).

Packet: ``FF FF FD 00 | ID | LEN_L LEN_H | INSTRUCTION | [ERROR] PARAMS... | CRC_L CRC_H`` where
LEN counts everything after itself (instruction, error, stuffed params, CRC). Byte stuffing:
inside instruction+params, every ``FF FF FD`` gets an extra ``FD`` so the header never appears
in the payload; LEN and the CRC cover the STUFFED bytes. CRC-16: polynomial 0x8005, initial
value 0, no reflection, no final xor, over everything from the header to the last param.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

HEADER = b"\xff\xff\xfd\x00"
BROADCAST_ID = 0xFE
INST_PING = 0x01
INST_READ = 0x02
INST_WRITE = 0x03
INST_REBOOT = 0x08
INST_STATUS = 0x55
INST_SYNC_READ = 0x82
INST_SYNC_WRITE = 0x83
_POLY = 0x8005


def _crc_table() -> tuple[int, ...]:
    table = []
    for byte in range(256):
        crc = byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ _POLY) if crc & 0x8000 else (crc << 1)
        table.append(crc & 0xFFFF)
    return tuple(table)


_TABLE = _crc_table()


def crc16(data: bytes) -> int:
    """CRC-16 of ``data`` (poly 0x8005, MSB first, init 0)."""
    crc = 0
    for b in data:
        crc = ((crc << 8) ^ _TABLE[((crc >> 8) ^ b) & 0xFF]) & 0xFFFF
    return crc


def stuff(body: bytes, prefix: bytes = b"") -> bytes:
    """``body`` with an FD inserted after each FF FF FD (``prefix``: the bytes before it)."""
    if b"\xff\xff\xfd" not in prefix[-2:] + body:
        return body
    out = bytearray()
    window = prefix[-2:]
    for b in body:
        out.append(b)
        if b == 0xFD and window == b"\xff\xff":
            out.append(0xFD)
        window = (window + bytes((b,)))[-2:]
    return bytes(out)


def unstuff(body: bytes, prefix: bytes = b"") -> bytes:
    """Inverse of :func:`stuff`: drop the FD that follows each FF FF FD."""
    if b"\xff\xff\xfd\xfd" not in prefix[-3:] + body:
        return body
    out = bytearray()
    window = prefix[-3:]
    for b in body:
        if b == 0xFD and window == b"\xff\xff\xfd":
            window = b""  # the stuffed byte starts nothing
            continue
        out.append(b)
        window = (window + bytes((b,)))[-3:]
    return bytes(out)


def encode(dxl_id: int, instruction: int, params: bytes = b"", error: int | None = None) -> bytes:
    """A complete packet: an instruction packet, or a status packet when ``error`` is given."""
    body = bytes((instruction,)) + (bytes((error,)) if error is not None else b"") + params
    head = HEADER + bytes((dxl_id,))
    stuffed = stuff(body, head + b"\x00\x00")  # LEN bytes never end in FF FF in practice
    length = len(stuffed) + 2
    packet = head + length.to_bytes(2, "little") + stuffed
    return packet + crc16(packet).to_bytes(2, "little")


def status(dxl_id: int, error: int, params: bytes = b"") -> bytes:
    """A status packet (instruction 0x55)."""
    return encode(dxl_id, INST_STATUS, params, error)


@dataclass(frozen=True)
class Packet:
    """A received packet with a good CRC (params unstuffed)."""

    dxl_id: int
    instruction: int
    params: bytes


@dataclass(frozen=True)
class BadCrc:
    """A received packet whose CRC did not match."""

    dxl_id: int


class Parser:
    """Splits a byte stream into packets; skips noise before a header."""

    def __init__(self) -> None:
        self._buf = bytearray()

    def feed(self, data: bytes) -> Iterator[Packet | BadCrc]:
        """Add bytes; yield every complete packet they finish."""
        self._buf += data
        while True:
            start = self._buf.find(HEADER)
            if start < 0:
                del self._buf[: max(0, len(self._buf) - 3)]
                return
            del self._buf[:start]
            if len(self._buf) < 7:
                return
            total = 7 + int.from_bytes(self._buf[5:7], "little")
            if len(self._buf) < total:
                return
            packet = bytes(self._buf[:total])
            del self._buf[:total]
            if total < 10 or crc16(packet[:-2]) != int.from_bytes(packet[-2:], "little"):
                yield BadCrc(packet[4])
                continue
            body = unstuff(packet[7:-2], packet[:7])
            yield Packet(packet[4], body[0], body[1:])
