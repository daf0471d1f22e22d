"""``thrustwalk calibrate {check,joints,esc}``: measure the robot into configs/robot/calibration.yaml.

* ``check [--seconds S]``: live joint angles with the current calibration (torque stays off:
  move each joint by hand and check sign and size before anything else).
* ``joints --pose stand|zero [--write]``: with the robot held in the reference pose, reads
  every servo, computes each joint's zero offset (directions and ratios kept), checks that
  every URDF range fits in one encoder turn, prints the table; ``--write`` saves it as
  calibrated.
* ``esc --measurements FILE.csv [--write]``: a thrust-stand sweep (rows ``pwm_us,thrust_n``)
  becomes the ESC command-to-rotor-speed table.

Nothing here writes to a device: the servos are opened read-only (the plant's dry-run mode).
docs/hardware.md walks through the procedure.
"""

from __future__ import annotations

import argparse
import datetime
import sys
import time
from pathlib import Path

import msgspec
import numpy as np

from shared.args import add_config_args, load_from_args, setup_logging
from shared.config import ConfigError, StackConfig
from shared.config.hardware import Calibration, dump_calibration
from shared.layout import JOINT_NAMES

HEADER = (
    "# Per-robot measurements for the hardware plant, written by `thrustwalk calibrate`\n"
    "# (docs/hardware.md). q = direction * (ticks - zero_offset_ticks) * 2*pi/4096 / ratio.\n"
)
_READS = 25


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """What to calibrate, its options, and the usual config arguments."""
    parser.add_argument("what", choices=("check", "joints", "esc"))
    parser.add_argument("--pose", choices=("stand", "zero"), default="stand")
    parser.add_argument("--measurements", type=Path, help="esc: CSV of pwm_us,thrust_n")
    parser.add_argument("--seconds", type=float, default=10.0, help="check: how long")
    parser.add_argument("--write", action="store_true", help="save the calibration file")
    parser.add_argument("--out", type=Path, default=None, help="default: configs/robot/...")
    add_config_args(parser)


def _save(cfg: StackConfig, cal: Calibration, out: Path | None) -> None:
    path = out or cfg.path("robot/calibration.yaml")
    path.write_text(HEADER + dump_calibration(cal))
    print(f"wrote {path}")


def _joints(cfg: StackConfig, args: argparse.Namespace) -> int:
    from services.hardware.calibration import range_problems, zero_offsets  # noqa: PLC0415
    from services.hardware.devices import servo_driver  # noqa: PLC0415
    from services.hardware.units import JointMap  # noqa: PLC0415
    from shared.robot import load_robot  # noqa: PLC0415 (pinocchio only when needed)

    model, params = load_robot(cfg)
    old = cfg.hardware.calibration
    centred = JointMap.from_calibration(Calibration(), 1.0)  # reads raw pulses, any old offsets
    driver = servo_driver(cfg, model, joint_map=centred, write=False)
    driver.connect()
    try:
        if args.what == "check":
            current = JointMap.from_calibration(old, 1.0)
            end = time.monotonic() + args.seconds
            print("  ".join(f"{n:>15}" for n in JOINT_NAMES))
            while time.monotonic() < end:
                driver.read()
                print("  ".join(f"{v:15.3f}" for v in current.position_rad(driver.last_ticks)))
                time.sleep(0.5)
            return 0
        samples = []
        for _ in range(_READS):
            if driver.read().fresh.all():
                samples.append(driver.last_ticks)
        if len(samples) < _READS // 2:
            print("calibrate: too many failed reads; check the bus", file=sys.stderr)
            return 1
    finally:
        driver.close()
    ticks = np.median(np.array(samples), axis=0)
    q_ref = np.asarray(params.stand.joint_angles_rad) if args.pose == "stand" else np.zeros(12)
    new = zero_offsets(old, ticks, q_ref)
    print(f"{'joint':<16}{'ticks':>7}{'old':>7}{'new':>7}{'moved':>7}")
    for name, raw in zip(JOINT_NAMES, ticks, strict=True):
        a, b = old.joints[name].zero_offset_ticks, new[name].zero_offset_ticks
        print(f"{name:<16}{raw:7.0f}{a:7d}{b:7d}{b - a:7d}")
    problems = range_problems(new, model.joint_lower_rad, model.joint_upper_rad)
    if problems:
        print("joint ranges cross the encoder's wrap (re-mount the horn):", file=sys.stderr)
        for p in problems:
            print(f"  {p}", file=sys.stderr)
        return 1
    if args.write:
        note = f"joints: {args.pose} pose, {datetime.datetime.now():%Y-%m-%d %H:%M}"
        _save(cfg, msgspec.structs.replace(old, joints=new, calibrated=True, note=note), args.out)
    return 0


def _esc(cfg: StackConfig, args: argparse.Namespace) -> int:
    from services.hardware.calibration import esc_table, read_thrust_stand  # noqa: PLC0415
    from shared.robot import load_robot  # noqa: PLC0415

    if args.measurements is None:
        print("calibrate esc: --measurements FILE.csv is required", file=sys.stderr)
        return 2
    _model, params = load_robot(cfg)
    old = cfg.hardware.calibration
    try:
        table = esc_table(
            read_thrust_stand(args.measurements),
            params.thruster.c_f_n_s2_per_rad2,
            old.esc.pwm_stop_us,
        )
    except ValueError as err:
        print(f"calibrate esc: {err}", file=sys.stderr)
        return 1
    print(f"{'pwm_us':>7}{'speed_rad_s':>13}")
    for pwm, v in zip(table.table_pwm_us, table.table_speed_rad_s, strict=True):
        print(f"{pwm:7d}{v:13.1f}")
    top = table.table_speed_rad_s[-1]
    if top < params.thruster.v_max_rad_s:
        print(f"note: the stand never reached v_max ({top:.0f} < {params.thruster.v_max_rad_s})")
    if args.write:
        _save(cfg, msgspec.structs.replace(old, esc=table), args.out)
    return 0


def run(args: argparse.Namespace) -> int:
    """Dispatch to the chosen calibration."""
    setup_logging(args.log_level, "calibrate")
    try:
        cfg = load_from_args(args)
    except ConfigError as err:
        print(f"calibrate: {err}", file=sys.stderr)
        return 2
    if args.what == "esc":
        return _esc(cfg, args)
    try:
        return _joints(cfg, args)
    except RuntimeError as err:  # DeviceError: no bus, no answer, wrong model
        print(f"calibrate: {err}", file=sys.stderr)
        return 1
