"""Every device unit conversion and frame change round-trips (services/hardware/units, frames)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from services.hardware.frames import FcFrames
from services.hardware.units import (
    AMPERE_PER_CURRENT_UNIT,
    RAD_PER_TICK,
    RAD_S_PER_VELOCITY_UNIT,
    EscMap,
    JointMap,
    to_signed,
    to_unsigned,
)
from shared.config.hardware import Calibration, EscCalibration, JointCalibration
from shared.config.robot import ThrusterParams
from shared.layout import JOINT_NAMES
from shared.rotations import matrix_to_rpy, rpy_to_matrix, rpy_to_quat_xyzw

THRUSTER = ThrusterParams(
    f_max_n=29.4,
    v_max_rad_s=733.04,
    c_f_n_s2_per_rad2=29.4 / 733.04**2,
    time_constant_s=0.05,
    c_tau_m=0.016,
    spin_direction=(1, -1, -1, 1),
)
ESC = EscCalibration(table_pwm_us=(1100, 1300, 1600, 1940), table_speed_rad_s=(0, 250, 500, 733.04))

joint_cal = st.builds(
    JointCalibration,
    zero_offset_ticks=st.integers(1000, 3000),
    direction=st.sampled_from([-1, 1]),
    ratio=st.sampled_from([1.0, 1.5, 2.0]),
)
calibrations = st.lists(joint_cal, min_size=12, max_size=12).map(
    lambda js: Calibration(joints=dict(zip(JOINT_NAMES, js, strict=True)))
)
KT = 2.409


def test_datasheet_units() -> None:
    jm = JointMap.from_calibration(
        Calibration(joints={n: JointCalibration() for n in JOINT_NAMES}), KT
    )
    assert jm.position_rad(np.full(12, 2048 + 1024))[0] == pytest.approx(math.pi / 2)
    assert jm.velocity_rad_s(np.full(12, 100))[0] == pytest.approx(100 * 0.229 * 2 * math.pi / 60)
    assert jm.torque_nm(np.full(12, 1000))[0] == pytest.approx(1000 * 2.69e-3 * KT)
    assert math.isclose(RAD_PER_TICK * 4096, 2 * math.pi)


@settings(max_examples=30)
@given(st.lists(st.integers(-(2**31), 2**31 - 1), min_size=1, max_size=20))
def test_signed_unsigned_round_trip_32(values: list[int]) -> None:
    assert to_signed(to_unsigned(values, 32), 32).tolist() == values


@settings(max_examples=30)
@given(st.lists(st.integers(-(2**15), 2**15 - 1), min_size=1, max_size=20))
def test_signed_unsigned_round_trip_16(values: list[int]) -> None:
    assert to_signed(to_unsigned(values, 16), 16).tolist() == values


@settings(max_examples=25)
@given(calibrations, st.lists(st.integers(0, 4095), min_size=12, max_size=12))
def test_position_ticks_round_trip_exact(cal: Calibration, ticks: list[int]) -> None:
    jm = JointMap.from_calibration(cal, KT)
    assert jm.position_ticks(jm.position_rad(ticks)).tolist() == ticks


@settings(max_examples=25)
@given(calibrations, st.lists(st.floats(-2.6, 2.6), min_size=12, max_size=12))
def test_position_rad_round_trip_within_half_a_pulse(cal: Calibration, q: list[float]) -> None:
    jm = JointMap.from_calibration(cal, KT)
    back = jm.position_rad(jm.position_ticks(q))
    assert np.all(np.abs(back - q) <= 0.5 * jm.tick_resolution_rad() + 1e-12)


@settings(max_examples=25)
@given(calibrations, st.lists(st.floats(-6.0, 6.0), min_size=12, max_size=12))
def test_velocity_round_trip(cal: Calibration, qd: list[float]) -> None:
    jm = JointMap.from_calibration(cal, KT)
    back = jm.velocity_rad_s(jm.velocity_raw(qd))
    assert np.all(np.abs(back - qd) <= 0.5 * RAD_S_PER_VELOCITY_UNIT / jm.ratio + 1e-12)


@settings(max_examples=25)
@given(calibrations, st.lists(st.floats(-12.0, 12.0), min_size=12, max_size=12))
def test_torque_round_trip(cal: Calibration, tau: list[float]) -> None:
    jm = JointMap.from_calibration(cal, KT)
    back = jm.torque_nm(jm.current_raw(tau))
    step = AMPERE_PER_CURRENT_UNIT * KT * jm.ratio
    assert np.all(np.abs(back - tau) <= 0.5 * step + 1e-12)


def test_direction_and_ratio_act_on_the_joint_side() -> None:
    joints = {n: JointCalibration() for n in JOINT_NAMES}
    joints["FL_knee"] = JointCalibration(zero_offset_ticks=1000, direction=-1, ratio=2.0)
    jm = JointMap.from_calibration(Calibration(joints=joints), KT)
    q = jm.position_rad(np.full(12, 1000 + 2048))
    assert q[2] == pytest.approx(-math.pi / 2)  # half a servo turn = a quarter joint turn, negated
    assert jm.torque_nm(np.full(12, 100))[2] == pytest.approx(-100 * 2.69e-3 * KT * 2.0)


@given(st.integers(1100, 1940))
def test_pwm_round_trip_exact_inside_the_table(pwm: int) -> None:
    esc = EscMap(ESC, THRUSTER)
    v = esc.speed_for_pwm([pwm])
    if v[0] > 0:
        assert esc.pwm_for_speed(v).tolist() == [pwm]


@given(st.floats(0.5, 733.0))
def test_speed_round_trip_within_one_microsecond_of_slope(v: float) -> None:
    esc = EscMap(ESC, THRUSTER)
    back = esc.speed_for_pwm(esc.pwm_for_speed([v]))[0]
    slope = max(np.diff(ESC.table_speed_rad_s) / np.diff(ESC.table_pwm_us))
    assert abs(back - v) <= 0.5 * slope + 1e-9


@given(st.floats(0.0, 29.4))
def test_thrust_speed_round_trip(f: float) -> None:
    esc = EscMap(ESC, THRUSTER)
    assert esc.thrust_for_speed(esc.speed_for_thrust([f]))[0] == pytest.approx(f, abs=1e-9)


def test_zero_thrust_stops_the_motor_and_limits_clip() -> None:
    esc = EscMap(ESC, THRUSTER)
    assert esc.pwm_for_thrust([0.0, -1.0, 29.4, 100.0]).tolist() == [1000, 1000, 1940, 1940]
    assert esc.thrust_for_pwm([1000, 1099, 1940]).tolist() == pytest.approx([0.0, 0.0, 29.4])


rpy_st = st.tuples(st.floats(-1.5, 1.5), st.floats(-1.4, 1.4), st.floats(-3.1, 3.1))


@given(rpy_st)
def test_rpy_matrix_quaternion_agree(rpy: tuple[float, float, float]) -> None:
    m = rpy_to_matrix(rpy)
    assert matrix_to_rpy(m) == pytest.approx(rpy, abs=1e-9)
    x, y, z, w = rpy_to_quat_xyzw(rpy)
    qm = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
    assert qm == pytest.approx(m, abs=1e-9)


@settings(max_examples=40)
@given(
    rpy_st,
    st.tuples(*[st.floats(-3, 3)] * 3),
    st.tuples(st.floats(-0.3, 0.3), st.floats(-0.3, 0.3), st.floats(-3.1, 3.1)),
    st.floats(-3.1, 3.1),
)
def test_fc_frames_round_trip(
    rpy: tuple[float, float, float],
    omega: tuple[float, float, float],
    mount: tuple[float, float, float],
    yaw0: float,
) -> None:
    emulator_side, driver_side = FcFrames(mount), FcFrames(mount)
    driver_side.yaw0_rad = yaw0
    fc_rpy, fc_rates = emulator_side.fc_attitude(rpy, omega, yaw0)
    back_rpy, back_omega = driver_side.body_attitude(fc_rpy, fc_rates)
    assert rpy_to_matrix(back_rpy) == pytest.approx(rpy_to_matrix(rpy), abs=1e-9)
    assert back_omega == pytest.approx(omega, abs=1e-9)
    f = np.array(omega) * 3.0
    assert driver_side.body_specific_force(emulator_side.fc_specific_force(f)) == pytest.approx(f)


def test_ned_to_z_up_conventions() -> None:
    frames = FcFrames((0.0, 0.0, 0.0))
    # First sample sets the heading: FC yaw 0.7 rad (NED) becomes yaw 0 in W.
    rpy, omega = frames.body_attitude((0.1, 0.2, 0.7), (0.5, 0.6, 0.7))
    assert rpy == pytest.approx([0.1, -0.2, 0.0])  # nose up in NED (pitch > 0) is pitch < 0 here
    assert omega == pytest.approx([0.5, -0.6, -0.7])
    rpy, _ = frames.body_attitude((0.0, 0.0, 0.9), (0, 0, 0))
    assert rpy[2] == pytest.approx(-0.2)  # turning right (NED yaw up) is yaw down with z up
    # At rest and level the accelerometer reads -1 g on FRD z: +g on the base's z (up).
    assert frames.body_specific_force((0.0, 0.0, -9.81)) == pytest.approx([0.0, 0.0, 9.81])
