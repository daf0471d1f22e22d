"""Builds the real drivers from the config (the one place that opens devices).

With ``hardware.emulate`` the emulators (``python -m services.hardware.emulators``) are started
first as a child process and the drivers are pointed at them: the pty links under
``emulator.link_dir`` and the FC URL of the config. With ``hardware.dry_run`` the drivers are
built with writes disabled. Real devices need a calibrated calibration file.
"""

from __future__ import annotations

import contextlib
import logging
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import msgspec

from services.hardware.fc_driver import MavlinkFc
from services.hardware.interfaces import DeviceError, FlightController, ServoBus
from services.hardware.servo_driver import ServoDriver
from services.hardware.units import JointMap
from shared.config.stack import StackConfig
from shared.launcher import ProcessGroup
from shared.robot import RobotModel

log = logging.getLogger(__name__)
EMULATOR_MODULE = "services.hardware.emulators"
_LINK_WAIT_S = 20.0
#: The emulators answer through the OS scheduler of a possibly busy machine, not a wire.
EMULATED_REPLY_MARGIN_MS = 25.0


@dataclass
class Devices:
    """The two device links (and the emulator process behind them, if any)."""

    servo: ServoBus
    fc: FlightController
    emulators: ProcessGroup | None = field(default=None)

    def close(self) -> None:
        """Close both links, then stop the emulators."""
        with contextlib.suppress(Exception):
            self.fc.close()
        with contextlib.suppress(Exception):
            self.servo.close()
        if self.emulators is not None:
            self.emulators.stop()


def emulator_links(cfg: StackConfig) -> list[Path]:
    """The pty link of each servo bus when emulating."""
    base = Path(cfg.hardware.emulator.link_dir)
    return [base / f"thrustwalk-{cfg.robot}-dxl{i}" for i in range(len(cfg.hardware.servo.buses))]


def start_emulators(cfg: StackConfig) -> ProcessGroup:
    """Start the emulator process for ``cfg`` and wait until its pty links exist."""
    links = emulator_links(cfg)
    for link in links:
        with contextlib.suppress(FileNotFoundError):
            link.unlink()
    group = ProcessGroup()
    argv = [
        sys.executable,
        "-m",
        EMULATOR_MODULE,
        "--stack-json",
        msgspec.json.encode(cfg).decode(),
    ]
    child = group.start("emulators", [*argv, "--exit-with-parent"])
    deadline = time.monotonic() + _LINK_WAIT_S
    while not all(link.exists() for link in links):
        if child.proc.poll() is not None or time.monotonic() > deadline:
            group.stop()
            raise DeviceError("emulators did not come up:\n" + "\n".join(child.tail))
        time.sleep(0.05)
    return group


def servo_ports(cfg: StackConfig) -> list[str]:
    """The serial device of each servo bus (the emulator links when emulating)."""
    if cfg.hardware.emulate:
        return [str(p) for p in emulator_links(cfg)]
    return [b.port for b in cfg.hardware.servo.buses]


def servo_driver(
    cfg: StackConfig, model: RobotModel, *, joint_map: JointMap | None = None, write: bool
) -> ServoDriver:
    """The servo driver for ``cfg`` (not connected); ``joint_map`` defaults to the calibration."""
    hw = cfg.hardware
    return ServoDriver(
        hw.servo,
        servo_ports(cfg),
        joint_map or JointMap.from_calibration(hw.calibration, hw.servo.torque_constant_nm_per_a),
        (model.joint_lower_rad, model.joint_upper_rad),
        write=write,
        reply_margin_ms=max(EMULATED_REPLY_MARGIN_MS, hw.servo.reply_margin_ms)
        if hw.emulate
        else None,
    )


def open_devices(cfg: StackConfig, model: RobotModel) -> Devices:
    """Connect the servo driver and the FC driver as the config says (module docstring)."""
    hw = cfg.hardware
    if not (hw.calibration.calibrated or hw.emulate or hw.dry_run):
        raise DeviceError(
            "the calibration (configs/robot/calibration.yaml) is a placeholder: run "
            "`thrustwalk calibrate joints` (or use --set hardware.dry_run=true to look first)"
        )
    emulators = start_emulators(cfg) if hw.emulate else None
    fc = MavlinkFc(hw.fc, hw.calibration.esc.pwm_stop_us, write=not hw.dry_run)
    try:
        servo = servo_driver(cfg, model, write=not hw.dry_run)
    except Exception:
        if emulators is not None:
            emulators.stop()
        raise
    devices = Devices(servo, fc, emulators)
    try:
        fc.connect()
        servo.connect()
    except Exception:
        devices.close()
        raise
    return devices
