"""Raibert placement, posture correction and the swing curve against hand-computed cases."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pinocchio as pin
import pytest

from services.gait.placement import hip_velocity, posture_dz, posture_targets, raibert_placement
from services.gait.swing import blend, bump, swing_position
from shared.rotations import tilt_matrix, to_body, to_level

FloatArray = npt.NDArray[np.float64]
P_REF = np.array([[0.2, 0.1], [0.2, -0.1], [-0.2, 0.1], [-0.2, -0.1]])
REFS = [(float(x), float(y)) for x, y in P_REF]


def _raibert(v: tuple[float, float], v_d: tuple[float, float], **kw: float) -> FloatArray:
    """(4, 2) touch-down points of the four P_REF feet."""
    return np.array([raibert_placement(ref, v, v_d, **kw) for ref in REFS])


def _dz(p_xy: FloatArray, pitch: float, roll: float, **kw: float) -> FloatArray:
    """(4,) posture corrections of the four feet ``p_xy``."""
    return np.array([posture_dz((float(x), float(y)), pitch, roll, **kw) for x, y in p_xy])


def test_raibert_hand_case() -> None:
    # p_d = p_ref + v T/2 + k (v - v_d), T = 0.25 s, k = 0.05 s, v = (0.3, -0.1), v_d = (0.4, 0)
    p_d = _raibert((0.3, -0.1), (0.4, 0.0), horizon_s=0.25, gain_s=0.05, max_step_m=1.0)
    dx = 0.3 * 0.125 + 0.05 * (0.3 - 0.4)  # 0.0325
    dy = -0.1 * 0.125 + 0.05 * (-0.1 - 0.0)  # -0.0175
    np.testing.assert_allclose(p_d, P_REF + np.array([dx, dy]), atol=1e-12)


def test_raibert_at_the_commanded_speed_is_the_neutral_point() -> None:
    v = (0.3, 0.0)
    p_d = _raibert(v, v, horizon_s=0.25, gain_s=0.1, max_step_m=1.0)
    np.testing.assert_allclose(p_d[:, 0] - P_REF[:, 0], 0.3 * 0.25 / 2)


def test_raibert_offset_is_capped() -> None:
    p_d = _raibert((5.0, -5.0), (0.0, 0.0), horizon_s=0.5, gain_s=0.1, max_step_m=0.12)
    np.testing.assert_allclose(p_d - P_REF, np.tile([0.12, -0.12], (4, 1)))


def test_hip_velocities_add_the_yaw_term() -> None:
    # omega z x (x, y) = (-y, x)
    np.testing.assert_allclose(hip_velocity(0.1, 0.0, 1.0, *REFS[0]), [0.1 - 0.1, 0.2])
    np.testing.assert_allclose(hip_velocity(0.1, 0.0, 1.0, *REFS[3]), [0.1 + 0.1, -0.2])


def test_posture_hand_case() -> None:
    # dz = x (-k_pitch) pitch + y k_roll roll at p = (0.2, 0.1), pitch 0.1, roll 0.05
    dz = _dz(P_REF, 0.1, 0.05, k_pitch=0.5, k_roll=0.8, max_dz_m=1.0)
    assert dz[0] == pytest.approx(0.2 * -0.5 * 0.1 + 0.1 * 0.8 * 0.05)  # -0.006
    assert dz[3] == pytest.approx(-0.2 * -0.5 * 0.1 + -0.1 * 0.8 * 0.05)  # +0.006
    capped = _dz(P_REF, 1.0, 0.0, k_pitch=1.0, k_roll=1.0, max_dz_m=0.03)
    np.testing.assert_allclose(np.abs(capped), 0.03)


@pytest.mark.parametrize(("roll", "pitch"), [(0.05, 0.0), (-0.05, 0.0), (0.0, 0.04), (0.03, -0.02)])
def test_posture_correction_levels_the_body(roll: float, pitch: float) -> None:
    """Feet on level ground under a tilted body: the corrected stance targets (in B), if the
    legs tracked them, would tilt the body the OTHER way, i.e. back toward level."""
    h = 0.45
    feet_h = np.column_stack((P_REF, np.full(4, -h)))  # level yaw frame H
    feet_b = np.array(tilt_matrix(roll, pitch)).T @ feet_h.T  # where the planted feet are in B
    feet_b = feet_b.T
    targets = feet_b.copy()
    targets[:, 2] = -h + _dz(feet_b[:, :2], pitch, roll, k_pitch=1, k_roll=1, max_dz_m=1)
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


def test_posture_targets_add_posture_dz_to_every_foot() -> None:
    rng = np.random.default_rng(4)
    kw = {"k_pitch": 1.3, "k_roll": 0.7, "max_dz_m": 0.03}
    for _ in range(200):
        feet = rng.uniform(-0.3, 0.3, (4, 3)).tolist()
        pitch, roll = rng.uniform(-0.3, 0.3, 2).tolist()
        got = posture_targets(feet, pitch, roll, **kw)
        want = [[x, y, z + posture_dz((x, y), pitch, roll, **kw)] for x, y, z in feet]
        assert got == want


def test_left_up_roll_raises_left_feet_nose_down_lowers_front_feet() -> None:
    dz = _dz(P_REF, 0.0, 0.1, k_pitch=1.0, k_roll=1.0, max_dz_m=1.0)
    assert dz[0] > 0 and dz[2] > 0 and dz[1] < 0 and dz[3] < 0  # left (FL, RL) up in B
    dz = _dz(P_REF, 0.1, 0.0, k_pitch=1.0, k_roll=1.0, max_dz_m=1.0)
    assert dz[0] < 0 and dz[1] < 0 and dz[2] > 0 and dz[3] > 0  # front down in B


def test_tilt_matrix_is_the_roll_pitch_part_of_zyx() -> None:
    for roll, pitch in [(0.1, 0.0), (0.0, -0.2), (0.3, 0.25)]:
        tilt = tilt_matrix(roll, pitch)
        np.testing.assert_allclose(tilt, pin.rpy.rpyToMatrix(roll, pitch, 0.0))
        p = (0.3, -0.2, -0.4)
        np.testing.assert_allclose(to_level(tilt, p), np.array(tilt) @ p, atol=1e-15)
        np.testing.assert_allclose(to_body(tilt, to_level(tilt, p)), p, atol=1e-15)


def test_swing_curve_ends_apex_and_end_velocities() -> None:
    start = (0.1, 0.1, -0.45)
    end = (0.2, 0.12, -0.44)
    v_ground = (-0.3, 0.05)  # stance feet move back in B at the walking speed
    duration = 0.25

    def at(tau: float) -> FloatArray:
        return np.array(
            swing_position(
                start,
                end,
                tau,
                0.05,
                start_vel_m_s=v_ground,
                end_vel_m_s=v_ground,
                duration_s=duration,
            )
        )

    np.testing.assert_allclose(at(0.0), start)
    np.testing.assert_allclose(at(1.0), end)
    assert at(0.5)[2] == pytest.approx(-0.445 + 0.05)
    eps = 1e-6
    v0 = (at(eps) - at(0.0)) / (eps * duration)  # m/s
    v1 = (at(1.0) - at(1.0 - eps)) / (eps * duration)
    np.testing.assert_allclose(v0, [-0.3, 0.05, 0.0], atol=1e-3)
    np.testing.assert_allclose(v1, [-0.3, 0.05, 0.0], atol=1e-3)
    taus = np.linspace(0, 1, 101)
    assert np.all(np.diff([blend(float(t)) for t in taus]) >= 0)
    assert bump(0.5) == pytest.approx(1.0)
    assert blend(-1.0) == 0.0 and blend(2.0) == 1.0  # clipped to [0, 1]
