"""Hardware config: the YAML mirrors the Python defaults; bad wiring or tables are named."""

from __future__ import annotations

import msgspec
import pytest
import yaml

from shared.config import ConfigError, load_stack
from shared.config.hardware import (
    Calibration,
    EscCalibration,
    HardwareConfig,
    dump_calibration,
    placeholder_calibration,
)


def test_default_yaml_is_the_python_default_with_the_calibration_file() -> None:
    hw = load_stack(["hardware=hardware/default.yaml"]).hardware
    assert msgspec.structs.replace(hw, calibration=placeholder_calibration()) == HardwareConfig()
    assert hw.calibration.joints == placeholder_calibration().joints
    assert not hw.calibration.calibrated  # the shipped file is a placeholder


def test_calibration_dump_loads_back() -> None:
    cal = placeholder_calibration()
    assert msgspec.convert(yaml.safe_load(dump_calibration(cal)), Calibration) == cal


@pytest.mark.parametrize(
    ("override", "words"),
    [
        ("hardware.servo.ids=[1,1,2,3,4,5,6,7,8,9,10,11]", "12 distinct IDs"),
        ("hardware.servo.buses=[{port: /dev/x, joints: [FL_knee]}]", "every joint exactly once"),
        ("hardware.fc.esc_channels=[1,1,2,3]", "4 distinct channels"),
        ("hardware.calibration.esc.table_pwm_us=[1500,1400]", "rise strictly"),
    ],
)
def test_bad_hardware_config_names_the_problem(override: str, words: str) -> None:
    with pytest.raises(ConfigError, match=words):
        load_stack([override])


def test_esc_stop_must_not_be_inside_the_table() -> None:
    with pytest.raises(ValueError, match="pwm_stop_us"):
        EscCalibration(pwm_stop_us=1200, table_pwm_us=(1100, 1900), table_speed_rad_s=(0, 700))
