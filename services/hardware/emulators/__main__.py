"""``python -m services.hardware.emulators [config args | --stack-json JSON]``: both emulators.

For the stack's ``hardware`` section: one Dynamixel bus per ``servo.buses`` entry on a pty,
linked at ``emulator.link_dir/thrustwalk-{robot}-dxl{i}``, servos with the configured IDs and
model number, at rest in the stand pose (through the calibration); and a flight controller
sending to the host and port of ``fc.url`` (which must be ``udpin:HOST:PORT``). Runs until
SIGTERM/SIGINT (or, with ``--exit-with-parent``, until the parent process is gone).
``--events FILE`` appends JSON lines ``{"t": monotonic s, "device", "kind", "detail"}``
for torque, arming and output changes (tests read it). ``--control-stdin`` takes fault
injections, one per line (answered ``OK ...`` or ``ERR ...`` on stdout)::

    silence fc on|off            silence servo ID on|off        corrupt N
    hwerror ID BITS              refuse_arm on|off              counts

(``counts`` answers ``OK {json}``: instructions per bus, MAVLink messages received by the FC.)
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import threading
from pathlib import Path
from typing import Any, TextIO

import msgspec
import numpy as np

from services.hardware.devices import emulator_links
from services.hardware.emulators.dxl_bus import DxlBusEmulator
from services.hardware.emulators.dxl_servo import ServoModel
from services.hardware.emulators.mavlink_fc import FcEmulator
from services.hardware.units import TICKS_PER_REV, JointMap
from shared.args import add_config_args, load_from_args, setup_logging
from shared.config.robot import load_robot_params
from shared.config.stack import StackConfig
from shared.layout import JOINT_NAMES


def fc_peer_url(fc_url: str) -> str:
    """The emulator's end of the driver's ``udpin:HOST:PORT``."""
    kind, _, address = fc_url.partition(":")
    if kind != "udpin":
        raise ValueError(f"emulating needs hardware.fc.url = udpin:HOST:PORT, got {fc_url!r}")
    host, _, port = address.rpartition(":")
    return f"udpout:{'127.0.0.1' if host in ('', '0.0.0.0') else host}:{port}"


class Emulators:
    """Every emulated device of one stack config."""

    def __init__(self, cfg: StackConfig, events: TextIO | None = None) -> None:
        """Open the ptys and the UDP link (not started)."""
        hw = cfg.hardware
        self._events = events
        self._lock = threading.Lock()
        params = load_robot_params(cfg.path(cfg.robot_model))
        jm = JointMap.from_calibration(hw.calibration, hw.servo.torque_constant_nm_per_a)
        start = jm.position_ticks(np.asarray(params.stand.joint_angles_rad))
        index = {name: i for i, name in enumerate(JOINT_NAMES)}
        em = hw.emulator
        speed = em.servo_speed_limit_rad_s * TICKS_PER_REV / (2 * np.pi)
        self.buses = []
        for bus, link in zip(hw.servo.buses, emulator_links(cfg), strict=True):
            servos = [
                ServoModel(
                    hw.servo.ids[index[j]],
                    hw.servo.model_number,
                    int(start[index[j]]),
                    em.servo_time_constant_s,
                    speed,
                )
                for j in bus.joints
            ]
            self.buses.append(
                DxlBusEmulator(
                    servos, link, corrupt_every=em.corrupt_every, on_event=self._servo_event
                )
            )
        self.fc = FcEmulator(
            fc_peer_url(hw.fc.url),
            em,
            esc_channels=hw.fc.esc_channels,
            stop_us=hw.calibration.esc.pwm_stop_us,
            mount_rpy_rad=hw.fc.imu_mount_rpy_rad,
            on_event=self._fc_event,
        )

    def _write(self, record: dict[str, Any]) -> None:
        if self._events is not None:
            with self._lock:
                self._events.write(json.dumps(record) + "\n")
                self._events.flush()

    def _servo_event(self, t: float, sid: int, kind: str, value: int) -> None:
        self._write({"t": t, "device": f"servo{sid}", "kind": kind, "detail": str(value)})

    def _fc_event(self, t: float, kind: str, detail: str) -> None:
        self._write({"t": t, "device": "fc", "kind": kind, "detail": detail})

    def command(self, line: str) -> str:
        """Apply one fault-injection line (module docstring); the answer."""
        words = line.split()
        on = words[-1:] == ["on"]
        servos = {s.id: (bus, s) for bus in self.buses for s in bus.servos.values()}
        match words:
            case ["silence", "fc", _]:
                self.fc.silence(on)
            case ["silence", "servo", sid, _] if int(sid) in servos:
                servos[int(sid)][0].silence(int(sid), on)
            case ["corrupt", n]:
                for bus in self.buses:
                    bus.corrupt_next(int(n))
            case ["hwerror", sid, bits] if int(sid) in servos:
                bus, servo = servos[int(sid)]
                with bus.lock:
                    servo.set_hardware_error(int(bits))
            case ["refuse_arm", _]:
                self.fc.refuse_arm = on
            case ["counts"]:
                counts = {"buses": [dict(b.counts) for b in self.buses], "fc": self.fc.counts}
                return f"OK {json.dumps(counts)}"
            case _:
                return f"ERR {line.strip()}"
        return f"OK {line.strip()}"

    def start(self) -> None:
        """Start every device thread."""
        for bus in self.buses:
            bus.start()
        self.fc.start()

    def close(self) -> None:
        """Stop everything and remove the links."""
        self.fc.close()
        for bus in self.buses:
            bus.close()


def main(argv: list[str] | None = None) -> int:
    """Run the emulators until stopped."""
    parser = argparse.ArgumentParser(prog="thrustwalk-emulators")
    add_config_args(parser)
    parser.add_argument("--stack-json", default=None, help="the whole stack config as JSON")
    parser.add_argument("--events", type=Path, default=None, help="append device events here")
    parser.add_argument("--exit-with-parent", action="store_true")
    parser.add_argument("--control-stdin", action="store_true", help="fault injection lines")
    args = parser.parse_args(argv)
    setup_logging(args.log_level, "emulators")
    if args.stack_json is not None:
        cfg = msgspec.json.decode(args.stack_json, type=StackConfig)
    else:
        cfg = load_from_args(args)
    stop = threading.Event()
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop.set())
    events = args.events.open("a") if args.events is not None else None
    emulators = Emulators(cfg, events)
    emulators.start()
    parent = os.getppid()
    print(f"READY {' '.join(b.port for b in emulators.buses)} {cfg.hardware.fc.url}", flush=True)
    if args.control_stdin:

        def control() -> None:
            for line in sys.stdin:
                print(emulators.command(line), flush=True)
            stop.set()

        threading.Thread(target=control, name="control", daemon=True).start()
    while not stop.wait(0.2):
        if args.exit_with_parent and os.getppid() != parent:
            break
    emulators.close()
    if events is not None:
        events.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
