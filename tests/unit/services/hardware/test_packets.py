"""The emulator's Protocol 2.0 framing agrees with dynamixel-sdk's (CRC, stuffing, parsing).

Parsing is checked against the driver's packet handler (services/hardware/dxl_protocol.py): the
SDK's own unstuffing drops a data byte in some packets (the regression test below).
"""

from __future__ import annotations

from dynamixel_sdk import Protocol2PacketHandler
from hypothesis import given
from hypothesis import strategies as st

from services.hardware.dxl_protocol import StuffingSafePacketHandler
from services.hardware.emulators import dxl_packets as pk

SDK = Protocol2PacketHandler()
DRIVER = StuffingSafePacketHandler()
HEADER_RUN = st.sampled_from([b"\xff\xff\xfd", b"\xff\xff\xfd\xfd", b"\xff", b"\xfd", b"\x00"])
payloads = st.lists(st.one_of(HEADER_RUN, st.binary(max_size=4)), max_size=12).map(b"".join)


def test_crc_of_the_e_manual_ping_example() -> None:
    # e-Manual, Protocol 2.0 ping example: FF FF FD 00 01 03 00 01 | CRC 19 4E.
    assert pk.encode(1, pk.INST_PING) == bytes.fromhex("FF FF FD 00 01 03 00 01 19 4E")


@given(st.binary(max_size=300))
def test_crc_matches_the_sdk(data: bytes) -> None:
    assert pk.crc16(data) == SDK.updateCRC(0, list(data), len(data))


@given(payloads)
def test_stuffing_matches_the_sdk_and_round_trips(params: bytes) -> None:
    packet = pk.encode(7, pk.INST_WRITE, params)
    body = bytes((pk.INST_WRITE,)) + params
    raw = [0xFF, 0xFF, 0xFD, 0x00, 7, *(len(body) + 2).to_bytes(2, "little"), *body, 0, 0]
    sdk = SDK.addStuffing(list(raw))  # returns the stuffed packet (with its new LEN)
    assert bytes(sdk[:-2]) == packet[:-2]
    assert pk.unstuff(packet[7:-2], packet[:7]) == body


@given(payloads, st.integers(1, 7))
def test_status_packets_parse_in_the_sdk(params: bytes, chunk: int) -> None:
    packet = pk.status(3, 0x80, params)
    assert SDK.updateCRC(0, list(packet), len(packet) - 2) == int.from_bytes(packet[-2:], "little")
    unstuffed = DRIVER.removeStuffing(list(packet))
    length = int.from_bytes(bytes(unstuffed[5:7]), "little")
    assert bytes(unstuffed[9 : 9 + length - 4]) == params
    # and in the emulator's own parser, fed in small pieces with noise in front
    parser = pk.Parser()
    stream = b"\x00\x12" + packet
    out = [p for i in range(0, len(stream), chunk) for p in parser.feed(stream[i : i + chunk])]
    assert out == [pk.Packet(3, pk.INST_STATUS, bytes((0x80,)) + params)]


def test_a_flipped_crc_is_reported_and_the_stream_recovers() -> None:
    good = pk.encode(4, pk.INST_READ, bytes((132, 0, 4, 0)))
    bad = good[:-1] + bytes((good[-1] ^ 1,))
    parser = pk.Parser()
    assert list(parser.feed(bad + good)) == [
        pk.BadCrc(4),
        pk.Packet(4, pk.INST_READ, bytes((132, 0, 4, 0))),
    ]


def test_the_sdks_unstuffing_drops_a_byte_that_the_drivers_keeps() -> None:
    """Found by the property above: after a real stuffing, the SDK (4.1.0) takes a later
    ``FF FD FD`` for stuffing too. The driver's handler parses the packet as sent."""
    params = bytes.fromhex("ffff fd ff fdfd".replace(" ", ""))
    packet = pk.status(3, 0x80, params)
    assert packet[9:16] == bytes.fromhex("ffff fdfd ff fdfd".replace(" ", ""))  # one stuffing
    ours = DRIVER.removeStuffing(list(packet))
    assert int.from_bytes(bytes(ours[5:7]), "little") == 4 + len(params)
    assert bytes(ours[9:-2]) == params and bytes(ours[-2:]) == packet[-2:]
    sdk = SDK.removeStuffing(list(packet))
    assert int.from_bytes(bytes(sdk[5:7]), "little") == 3 + len(params)  # a byte short
