"""Calibration arithmetic behind ``thrustwalk calibrate`` (pure; the CLI does the I/O).

* Joint zero offsets: with the robot held in a reference pose q_ref (the stand pose on a jig,
  or every joint at its URDF zero), the servo reads ``ticks``; the offset that makes the
  reading mean q_ref is ``ticks - direction * q_ref * ratio / (2π/4096)``. Directions and
  ratios are not measured here: they are a wiring fact the operator checks first
  (``thrustwalk calibrate check`` shows live angles).
* ESC table: thrust-stand rows (PWM µs, thrust N) of one propulsion unit become rotor speeds
  v = sqrt(f / c_f); the table starts at the last command that gave no thrust (spin-up) and
  keeps the rows where speed rises strictly.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import msgspec
import numpy as np
import numpy.typing as npt

from services.hardware.units import POSITION_MAX_TICKS, RAD_PER_TICK
from shared.config.hardware import Calibration, EscCalibration, JointCalibration
from shared.layout import JOINT_NAMES

FloatArray = npt.NDArray[np.float64]
_NO_THRUST_N = 0.05  # below this a stand reading counts as "not spinning"


def zero_offsets(
    cal: Calibration, ticks: npt.ArrayLike, q_ref_rad: npt.ArrayLike
) -> dict[str, JointCalibration]:
    """New per-joint calibration: ``cal``'s directions and ratios, offsets from ``ticks``."""
    out: dict[str, JointCalibration] = {}
    for name, raw, q in zip(JOINT_NAMES, np.asarray(ticks), np.asarray(q_ref_rad), strict=True):
        old = cal.joints[name]
        offset = round(float(raw) - old.direction * float(q) * old.ratio / RAD_PER_TICK)
        out[name] = msgspec.structs.replace(old, zero_offset_ticks=offset)
    return out


def range_problems(
    joints: dict[str, JointCalibration], lower_rad: FloatArray, upper_rad: FloatArray
) -> list[str]:
    """Joints whose URDF range does not fit in one encoder turn (0..4095) with ``joints``."""
    bad = []
    for name, lo, hi in zip(JOINT_NAMES, lower_rad, upper_rad, strict=True):
        j = joints[name]
        ends = [j.zero_offset_ticks + j.direction * q * j.ratio / RAD_PER_TICK for q in (lo, hi)]
        if min(ends) < 0 or max(ends) > POSITION_MAX_TICKS:
            bad.append(f"{name}: {min(ends):.0f}..{max(ends):.0f} pulses")
    return bad


def read_thrust_stand(path: Path) -> list[tuple[float, float]]:
    """Rows ``pwm_us, thrust_n`` of a CSV file (a header line is allowed)."""
    rows = []
    with path.open() as f:
        for row in csv.reader(f):
            if not row or row[0].strip().startswith("#"):
                continue
            try:
                rows.append((float(row[0]), float(row[1])))
            except ValueError:
                if rows:
                    raise
    if len(rows) < 3:
        raise ValueError(f"{path}: need at least 3 rows of pwm_us, thrust_n")
    return rows


def esc_table(rows: list[tuple[float, float]], c_f: float, pwm_stop_us: int) -> EscCalibration:
    """The ESC calibration for thrust-stand rows (module docstring)."""
    ordered = sorted(rows)
    idle = [pwm for pwm, f in ordered if f < _NO_THRUST_N]
    start = max(idle) if idle else ordered[0][0]
    pwm_out, speed_out = [round(start)], [0.0]
    for pwm, f in ordered:
        if pwm <= start or f < _NO_THRUST_N:
            continue
        v = math.sqrt(f / c_f)
        if round(pwm) > pwm_out[-1] and v > speed_out[-1]:
            pwm_out.append(round(pwm))
            speed_out.append(v)
    if len(pwm_out) < 2:
        raise ValueError("no row above spin-up gave thrust: nothing to build a table from")
    return EscCalibration(
        pwm_stop_us=min(pwm_stop_us, pwm_out[0]),
        table_pwm_us=tuple(pwm_out),
        table_speed_rad_s=tuple(round(v, 2) for v in speed_out),
    )
