"""An emulated Dynamixel bus on a pseudo-terminal: the driver opens the pty like a U2D2.

:class:`DxlBusEmulator` owns a pty pair and a thread that parses instruction packets from the
master side and answers as the servos on the bus would: PING (also broadcast), READ, WRITE,
SYNC READ (each listed servo answers in order), SYNC WRITE, REBOOT; anything else gets an
Instruction error. An instruction whose CRC fails gets a CRC-error status. The servos move
(``ServoModel.advance``) before every packet is handled.

Faults for tests: ``corrupt_next(n)`` / ``corrupt_every`` flip the CRC of status packets,
``silence(id)`` makes a servo stop answering, ``ServoModel.set_hardware_error``. ``counts``
tallies the instructions received (a dry run must show no WRITE / SYNC WRITE), and
``on_event`` reports torque changes with a monotonic time stamp.
"""

from __future__ import annotations

import contextlib
import os
import select
import threading
import time
import tty
from collections import Counter
from collections.abc import Callable
from pathlib import Path

from services.hardware import dxl_table as tbl
from services.hardware.emulators import dxl_packets as pk
from services.hardware.emulators.dxl_servo import ServoModel

_MIN_STEP_S = 0.0005  # dynamics step at most this often (several packets arrive per tick)
EventSink = Callable[[float, int, str, int], None]  # (monotonic s, id, field name, value)


class DxlBusEmulator:
    """Servos on one emulated serial line (see the module docstring)."""

    def __init__(
        self,
        servos: list[ServoModel],
        link: Path | None = None,
        *,
        corrupt_every: int = 0,
        on_event: EventSink | None = None,
    ) -> None:
        """Open the pty; ``link`` (optional) becomes a symlink to its device path."""
        self.servos = {s.id: s for s in servos}
        self.master, self._slave = os.openpty()
        tty.setraw(self._slave)
        self.device = os.ttyname(self._slave)
        self.link = link
        if link is not None:
            tmp = link.with_name(link.name + ".tmp")
            with contextlib.suppress(FileNotFoundError):
                tmp.unlink()
            tmp.symlink_to(self.device)
            tmp.replace(link)
        self.port = str(link) if link is not None else self.device
        self.corrupt_every = corrupt_every
        self.counts: Counter[str] = Counter()
        self._corrupt_next = 0
        self._silent: set[int] = set()
        self._on_event = on_event
        self._parser = pk.Parser()
        self._last = time.monotonic()
        self.lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="dxl-emulator", daemon=True)

    # -- control (tests) ------------------------------------------------------------------

    def start(self) -> DxlBusEmulator:
        """Start answering."""
        self._thread.start()
        return self

    def corrupt_next(self, n: int = 1) -> None:
        """Flip the CRC of the next ``n`` status packets."""
        with self.lock:
            self._corrupt_next += n

    def silence(self, dxl_id: int, silent: bool = True) -> None:
        """Make servo ``dxl_id`` stop (or resume) answering."""
        with self.lock:
            (self._silent.add if silent else self._silent.discard)(dxl_id)

    def close(self) -> None:
        """Stop the thread, close the pty, remove the link."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        for fd in (self.master, self._slave):
            with contextlib.suppress(OSError):
                os.close(fd)
        if self.link is not None and self.link.is_symlink():
            with contextlib.suppress(FileNotFoundError):
                self.link.unlink()

    # -- the bus --------------------------------------------------------------------------

    def _loop(self) -> None:
        while not self._stop.is_set():
            ready, _, _ = select.select([self.master], [], [], 0.01)
            if not ready:
                with self.lock:
                    self._advance()
                continue
            try:
                data = os.read(self.master, 4096)
            except OSError:
                time.sleep(0.01)  # no client on the slave side yet
                continue
            with self.lock:
                for item in self._parser.feed(data):
                    self._advance()
                    for reply in self._handle(item):
                        self._send(reply)

    def _advance(self) -> None:
        now = time.monotonic()
        if now - self._last < _MIN_STEP_S:
            return
        for servo in self.servos.values():
            servo.advance(now - self._last)
        self._last = now

    def _send(self, packet: bytes) -> None:
        self.counts["status"] += 1
        bad = self._corrupt_next > 0 or (
            self.corrupt_every > 0 and self.counts["status"] % self.corrupt_every == 0
        )
        if bad:
            self._corrupt_next = max(0, self._corrupt_next - 1)
            self.counts["corrupted"] += 1
            packet = packet[:-1] + bytes(((packet[-1] ^ 0x5A),))
        os.write(self.master, packet)

    def _answer(self, sid: int, error: int, params: bytes = b"") -> list[bytes]:
        if sid in self._silent or sid not in self.servos:
            return []
        return [pk.status(sid, self.servos[sid].error_byte(error), params)]

    def _handle(self, item: pk.Packet | pk.BadCrc) -> list[bytes]:
        if isinstance(item, pk.BadCrc):
            self.counts["bad_crc"] += 1
            return self._answer(item.dxl_id, tbl.ERROR_CRC)
        inst, p, sid = item.instruction, item.params, item.dxl_id
        self.counts[f"inst_{inst:#04x}"] += 1
        targets = sorted(self.servos) if sid == pk.BROADCAST_ID else [sid]
        if inst == pk.INST_PING:
            out: list[bytes] = []
            for t in targets:
                s = self.servos.get(t)
                if s is not None:
                    info = s.get(tbl.MODEL_NUMBER).to_bytes(2, "little")
                    out += self._answer(t, 0, info + bytes((s.get(tbl.FIRMWARE_VERSION),)))
            return out
        if inst == pk.INST_READ and len(p) == 4 and sid in self.servos:
            error, data = self.servos[sid].read(_u16(p, 0), _u16(p, 2))
            return self._answer(sid, error, data)
        if inst == pk.INST_WRITE and len(p) > 2:
            out = []
            for t in targets:
                if t in self.servos:
                    error = self._write(t, _u16(p, 0), p[2:])
                    out += self._answer(t, error) if sid != pk.BROADCAST_ID else []
            return out
        if inst == pk.INST_SYNC_READ and len(p) > 4:
            address, length = _u16(p, 0), _u16(p, 2)
            out = []
            for t in p[4:]:
                if t in self.servos:
                    error, data = self.servos[t].read(address, length)
                    out += self._answer(t, error, data)
            return out
        if inst == pk.INST_SYNC_WRITE and len(p) > 4:
            address, length = _u16(p, 0), _u16(p, 2)
            for k in range(4, len(p) - length, length + 1):
                if p[k] in self.servos:
                    self._write(p[k], address, p[k + 1 : k + 1 + length])
            return []
        if inst == pk.INST_REBOOT and sid in self.servos:
            self.servos[sid].reboot()
            return self._answer(sid, 0)
        return self._answer(sid, tbl.ERROR_INSTRUCTION)

    def _write(self, sid: int, address: int, data: bytes) -> int:
        servo = self.servos[sid]
        before = servo.torque_on
        error = servo.write(address, data)
        if self._on_event is not None and servo.torque_on != before:
            self._on_event(time.monotonic(), sid, "torque_enable", int(servo.torque_on))
        return error


def _u16(p: bytes, at: int) -> int:
    return int.from_bytes(p[at : at + 2], "little")
