"""Raibert placement, posture correction and the swing curve against hand-computed cases."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pinocchio as pin
import pytest

from services.gait.placement import hip_velocities, posture_dz, raibert_placement, tilt_matrix
from services.gait.swing import blend, bump, swing_positions

FloatArray = npt.NDArray[np.float64]
P_REF = np.array([[0.2, 0.1], [0.2, -0.1], [-0.2, 0.1], [-0.2, -0.1]])


def test_raibert_hand_case() -> None:
    # p_d = p_ref + v T/2 + k (v - v_d), T = 0.25 s, k = 0.05 s, v = (0.3, -0.1), v_d = (0.4, 0)
    p_d = raibert_placement(
        P_REF,
        np.array([0.3, -0.1]),
        np.array([0.4, 0.0]),
        horizon_s=0.25,
        gain_s=0.05,
        max_step_m=1.0,
    )
    dx = 0.3 * 0.125 + 0.05 * (0.3 - 0.4)  # 0.0325
    dy = -0.1 * 0.125 + 0.05 * (-0.1 - 0.0)  # -0.0175
    np.testing.assert_allclose(p_d, P_REF + np.array([dx, dy]), atol=1e-12)


def test_raibert_at_the_commanded_speed_is_the_neutral_point() -> None:
    v = np.array([0.3, 0.0])
    p_d = raibert_placement(P_REF, v, v, horizon_s=0.25, gain_s=0.1, max_step_m=1.0)
    np.testing.assert_allclose(p_d[:, 0] - P_REF[:, 0], 0.3 * 0.25 / 2)


def test_raibert_offset_is_capped() -> None:
    p_d = raibert_placement(
        P_REF, np.array([5.0, -5.0]), np.zeros(2), horizon_s=0.5, gain_s=0.1, max_step_m=0.12
    )
    np.testing.assert_allclose(p_d - P_REF, np.tile([0.12, -0.12], (4, 1)))


def test_hip_velocities_add_the_yaw_term() -> None:
    v = hip_velocities(np.array([0.1, 0.0]), 1.0, P_REF)
    # omega z x (x, y) = (-y, x)
    np.testing.assert_allclose(v[0], [0.1 - 0.1, 0.2])
    np.testing.assert_allclose(v[3], [0.1 + 0.1, -0.2])


def test_posture_hand_case() -> None:
    # dz = x (-k_pitch) pitch + y k_roll roll at p = (0.2, 0.1), pitch 0.1, roll 0.05
    dz = posture_dz(P_REF, 0.1, 0.05, k_pitch=0.5, k_roll=0.8, max_dz_m=1.0)
    assert dz[0] == pytest.approx(0.2 * -0.5 * 0.1 + 0.1 * 0.8 * 0.05)  # -0.006
    assert dz[3] == pytest.approx(-0.2 * -0.5 * 0.1 + -0.1 * 0.8 * 0.05)  # +0.006
    capped = posture_dz(P_REF, 1.0, 0.0, k_pitch=1.0, k_roll=1.0, max_dz_m=0.03)
    np.testing.assert_allclose(np.abs(capped), 0.03)


@pytest.mark.parametrize(("roll", "pitch"), [(0.05, 0.0), (-0.05, 0.0), (0.0, 0.04), (0.03, -0.02)])
def test_posture_correction_levels_the_body(roll: float, pitch: float) -> None:
    """Feet on level ground under a tilted body: the corrected stance targets (in B), if the
    legs tracked them, would tilt the body the OTHER way, i.e. back toward level."""
    h = 0.45
    feet_h = np.column_stack((P_REF, np.full(4, -h)))  # level yaw frame H
    feet_b = feet_h @ tilt_matrix(roll, pitch)  # where the planted feet are in B now
    targets = feet_b.copy()
    targets[:, 2] = -h + posture_dz(feet_b[:, :2], pitch, roll, k_pitch=1, k_roll=1, max_dz_m=1)
    # Body attitude implied by feet at `targets` on level ground: z_B = -h - roll y + pitch x.
    a = np.column_stack((targets[:, 0], -targets[:, 1], np.ones(4)))
    implied_pitch, implied_roll, _ = np.linalg.lstsq(a, targets[:, 2] + 0.0, rcond=None)[0]
    if roll:
        assert np.sign(implied_roll) == -np.sign(roll)
    if pitch:
        assert np.sign(implied_pitch) == -np.sign(pitch)
    # Unit gain = the tilt mirrored, to first order.
    assert implied_roll == pytest.approx(-roll, abs=2e-3)
    assert implied_pitch == pytest.approx(-pitch, abs=2e-3)


def test_left_up_roll_raises_left_feet_nose_down_lowers_front_feet() -> None:
    dz = posture_dz(P_REF, 0.0, 0.1, k_pitch=1.0, k_roll=1.0, max_dz_m=1.0)
    assert dz[0] > 0 and dz[2] > 0 and dz[1] < 0 and dz[3] < 0  # left (FL, RL) up in B
    dz = posture_dz(P_REF, 0.1, 0.0, k_pitch=1.0, k_roll=1.0, max_dz_m=1.0)
    assert dz[0] < 0 and dz[1] < 0 and dz[2] > 0 and dz[3] > 0  # front down in B


def test_tilt_matrix_is_the_roll_pitch_part_of_zyx() -> None:
    for roll, pitch in [(0.1, 0.0), (0.0, -0.2), (0.3, 0.25)]:
        np.testing.assert_allclose(tilt_matrix(roll, pitch), pin.rpy.rpyToMatrix(roll, pitch, 0.0))


def test_swing_curve_ends_apex_and_end_velocities() -> None:
    start = np.array([[0.1, 0.1, -0.45]])
    end = np.array([[0.2, 0.12, -0.44]])
    v_ground = np.array([[-0.3, 0.05]])  # stance feet move back in B at the walking speed
    duration = 0.25

    def at(tau: float) -> FloatArray:
        pos: FloatArray = swing_positions(
            start,
            end,
            np.array([tau]),
            0.05,
            start_vel_m_s=v_ground,
            end_vel_m_s=v_ground,
            duration_s=duration,
        )[0]
        return pos

    np.testing.assert_allclose(at(0.0), start[0])
    np.testing.assert_allclose(at(1.0), end[0])
    assert at(0.5)[2] == pytest.approx(-0.445 + 0.05)
    eps = 1e-6
    v0 = (at(eps) - at(0.0)) / (eps * duration)  # m/s
    v1 = (at(1.0) - at(1.0 - eps)) / (eps * duration)
    np.testing.assert_allclose(v0, [-0.3, 0.05, 0.0], atol=1e-3)
    np.testing.assert_allclose(v1, [-0.3, 0.05, 0.0], atol=1e-3)
    taus = np.linspace(0, 1, 101)
    assert np.all(np.diff(blend(taus)) >= 0)
    assert bump(np.array([0.5]))[0] == pytest.approx(1.0)
