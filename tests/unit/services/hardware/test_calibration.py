"""Calibration arithmetic: zero offsets from a reference pose, encoder-range check, ESC table."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from services.hardware.calibration import esc_table, range_problems, read_thrust_stand, zero_offsets
from services.hardware.units import EscMap, JointMap
from shared.config.hardware import Calibration, JointCalibration
from shared.config.robot import ThrusterParams
from shared.layout import JOINT_NAMES

STAND = np.array([0.0, 0.6981, -1.0530] * 4)
LOWER, UPPER = np.array([-0.8, -1.2, -2.6] * 4), np.array([0.8, 1.8, 0.0] * 4)
C_F = 29.4 / 733.04**2


def test_offsets_from_a_reference_pose_recover_the_true_calibration() -> None:
    truth = Calibration(
        joints={
            n: JointCalibration(
                zero_offset_ticks=1900 + 23 * i, direction=(1, -1)[i % 2], ratio=1.5
            )
            for i, n in enumerate(JOINT_NAMES)
        }
    )
    ticks = JointMap.from_calibration(truth, 1.0).position_ticks(STAND)
    guess = Calibration(
        joints={
            n: JointCalibration(direction=j.direction, ratio=1.5) for n, j in truth.joints.items()
        }
    )
    assert zero_offsets(guess, ticks, STAND) == truth.joints


def test_a_range_across_the_wrap_is_named() -> None:
    joints = {n: JointCalibration() for n in JOINT_NAMES}
    assert range_problems(joints, LOWER, UPPER) == []
    joints["FR_knee"] = JointCalibration(zero_offset_ticks=100)
    (problem,) = range_problems(joints, LOWER, UPPER)
    assert problem.startswith("FR_knee")


def test_esc_table_from_a_thrust_stand_sweep(tmp_path: Path) -> None:
    csv = tmp_path / "stand.csv"
    rows = ["pwm_us,thrust_n", "1000,0", "1050,0.0", "1100,0.01"]
    true_v = {1200: 150.0, 1400: 380.0, 1600: 560.0, 1800: 690.0, 1900: 733.0}
    rows += [f"{p},{C_F * v * v:.6f}" for p, v in true_v.items()]
    rows.append("1850,0.5")  # a glitch: less thrust than at 1800 -> dropped (not monotonic)
    csv.write_text("\n".join(rows) + "\n")
    table = esc_table(read_thrust_stand(csv), C_F, 1000)
    assert table.table_pwm_us == (1100, 1200, 1400, 1600, 1800, 1900)
    assert table.table_speed_rad_s == pytest.approx((0, 150, 380, 560, 690, 733), abs=0.01)
    thruster = ThrusterParams(
        f_max_n=29.4,
        v_max_rad_s=733.04,
        c_f_n_s2_per_rad2=C_F,
        time_constant_s=0.05,
        c_tau_m=0.0,
        spin_direction=(1, -1, -1, 1),
    )
    esc = EscMap(table, thruster)
    assert esc.pwm_for_speed([380.0]).tolist() == [1400]


def test_too_few_rows_are_refused(tmp_path: Path) -> None:
    csv = tmp_path / "short.csv"
    csv.write_text("1000,0\n1500,3\n")
    with pytest.raises(ValueError, match="at least 3 rows"):
        read_thrust_stand(csv)
