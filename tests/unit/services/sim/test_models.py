"""The sim's pure pieces: servo envelope, delay line, thruster, domain draws, push schedule."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import numpy.typing as npt
import pytest

from services.sim.domain import sample_domain
from services.sim.pushes import PushSchedule
from services.sim.servo import SPEED_RAMP, DelayLine, ServoBank
from services.sim.thruster import ThrusterBank
from shared.config import ConfigError, load_stack
from shared.config.robot import RobotParams, load_robot_params
from shared.config.sim import DomainConfig, PushLimits
from shared.messages import Push

FloatArray = npt.NDArray[np.float64]
PARAMS = Path(__file__).resolve().parents[4] / "configs" / "robot" / "husky_beta.yaml"


@pytest.fixture(scope="module")
def params() -> RobotParams:
    return load_robot_params(PARAMS)


def test_servo_is_pd_within_the_torque_limits(params: RobotParams) -> None:
    bank = ServoBank(params.servo)
    zero = np.zeros(12)
    small = bank.torque_nm(np.full(12, 0.01), zero, zero)
    np.testing.assert_allclose(small, 0.01 * np.array(params.servo.kp_nm_per_rad()))
    damped = bank.torque_nm(zero, zero, np.full(12, 0.5))
    np.testing.assert_allclose(damped, -0.5 * np.array(params.servo.kd_nm_s_per_rad()))
    big = bank.torque_nm(np.full(12, 2.0), zero, zero)
    np.testing.assert_allclose(big, params.servo.torque_limits_nm())  # 9.9 hips, 10.6 knees
    assert big[2] == pytest.approx(10.6) and big[0] == pytest.approx(9.9)


def test_servo_speed_envelope_cuts_torque_along_the_motion_only(params: RobotParams) -> None:
    bank = ServoBank(params.servo)
    limit = np.array(params.servo.torque_limits_nm())
    v_max = params.servo.speed_limit_rad_s
    below = bank.limit(np.full(12, 100.0), np.full(12, 0.9 * v_max))
    np.testing.assert_allclose(below, limit)  # full torque up to 90 % of the speed limit
    ramp = bank.limit(np.full(12, 100.0), np.full(12, 0.95 * v_max))
    np.testing.assert_allclose(ramp, 0.5 * limit)
    at_limit = bank.limit(np.full(12, 100.0), np.full(12, v_max))
    np.testing.assert_allclose(at_limit, 0.0)
    backwards = bank.limit(np.full(12, -100.0), np.full(12, -1.2 * v_max))
    np.testing.assert_allclose(backwards, 0.0)
    braking = bank.limit(np.full(12, -100.0), np.full(12, 2 * v_max))
    np.testing.assert_allclose(braking, -limit)


def test_servo_kp_scale(params: RobotParams) -> None:
    bank = ServoBank(params.servo, kp_scale=0.5)
    np.testing.assert_allclose(bank.kp_nm_per_rad, 0.5 * np.array(params.servo.kp_nm_per_rad()))


@pytest.mark.parametrize("delay", [0, 1, 3])
def test_delay_line_delays_by_whole_ticks(delay: int) -> None:
    line = DelayLine(delay, np.zeros(1))
    out = [float(line.push(np.array([float(k + 1)]))[0]) for k in range(6)]
    assert out == [0.0] * delay + [float(k + 1) for k in range(6 - delay)]


def test_thruster_lag_thrust_and_drag(params: RobotParams) -> None:
    th = params.thruster
    bank = ThrusterBank(th, dt_s=0.001)
    bank.command(np.array([th.v_max_rad_s, -5.0, 2 * th.v_max_rad_s, 0.0]))
    np.testing.assert_allclose(bank.speed_cmd_rad_s, [th.v_max_rad_s, 0.0, th.v_max_rad_s, 0.0])
    for _ in range(round(th.time_constant_s / 0.001)):
        bank.step()
    np.testing.assert_allclose(bank.speed_rad_s[0], th.v_max_rad_s * (1 - np.exp(-1)), rtol=1e-9)
    bank.set_speed(np.array([th.speed_rad_s(10.0), 0.0, 0.0, th.speed_rad_s(10.0)]))
    thrust = bank.thrust_n()
    np.testing.assert_allclose(thrust, [10.0, 0.0, 0.0, 10.0])
    axes = np.array([[0.0, 1.0, 0.0], [0.0, -1.0, 0.0], [0.0, 1.0, 0.0], [0.0, -1.0, 0.0]])
    drag = bank.drag_torque_nm(axes, thrust)
    np.testing.assert_allclose(drag[0], [0.0, -th.spin_direction[0] * th.c_tau_m * 10.0, 0.0])
    np.testing.assert_allclose(drag[3], [0.0, th.spin_direction[3] * th.c_tau_m * 10.0, 0.0])
    scaled = ThrusterBank(th, dt_s=0.001, thrust_scale=1.2)
    scaled.set_speed(np.full(4, th.speed_rad_s(10.0)))
    np.testing.assert_allclose(scaled.thrust_n(), 12.0)


def test_spun_down_rotors_stop(params: RobotParams) -> None:
    bank = ThrusterBank(params.thruster, dt_s=0.001)
    bank.set_speed(np.full(4, 100.0))
    bank.command(np.zeros(4))
    for _ in range(2000):
        bank.step()
    assert not bank.any_active()


def test_domain_draws_are_seeded_and_within_ranges(params: RobotParams) -> None:
    cfg = DomainConfig(
        mass_scale=(0.9, 1.1),
        friction=(0.5, 1.0),
        servo_kp_scale=(0.8, 1.2),
        thrust_scale=(0.9, 1.0),
        latency_ticks=(0, 4),
        init_xy_offset_m=((-0.1, 0.1), (0.0, 0.2)),
    )
    draws = [sample_domain(cfg, params, seed) for seed in range(50)]
    assert sample_domain(cfg, params, 7) == draws[7]
    assert len({d.mass_scale for d in draws}) == 50
    assert all(0.9 <= d.mass_scale <= 1.1 and 0.5 <= d.friction <= 1.0 for d in draws)
    assert {d.latency_ticks for d in draws} == {0, 1, 2, 3, 4}
    assert all(-0.1 <= d.init_xy_offset_m[0] <= 0.1 for d in draws)
    nominal = sample_domain(DomainConfig(), params, 3, extra_xy_offset_m=(0.5, -0.5))
    assert nominal.friction == params.contact.foot_friction
    assert nominal.mass_scale == 1.0 and nominal.init_xy_offset_m == (0.5, -0.5)


def test_domain_ranges_are_validated_from_the_command_line() -> None:
    cfg = load_stack(["sim.domain.mass_scale=[0.9, 1.1]", "sim.domain.latency_ticks=[0, 4]"])
    assert cfg.sim.domain.mass_scale == (0.9, 1.1)
    with pytest.raises(ConfigError, match="mass_scale"):
        load_stack(["sim.domain.mass_scale=[1.2, 1.1]"])
    with pytest.raises(ConfigError, match="latency_ticks"):
        load_stack(["sim.domain.latency_ticks=[-1, 2]"])


def test_push_schedule_converts_times_to_physics_steps() -> None:
    sched = PushSchedule(PushLimits(), physics_hz=1000)
    ack = sched.request(Push(force_world_n=(0.0, 15.0, 0.0), duration_s=0.5, start_s=2.0), 100)
    assert ack.accepted and ack.start_s == 2.0 and ack.push_id == "push-1"
    assert sched.force_at(1999)[1] == 0.0
    assert sched.force_at(2000)[1] == 15.0 and sched.force_at(2499)[1] == 15.0
    assert sched.force_at(2500)[1] == 0.0
    now = sched.request(Push(force_world_n=(1.0, 0.0, 0.0), duration_s=0.1, push_id="a"), 300)
    assert now.accepted and now.start_s == 0.3 and now.push_id == "a"
    sched.drop_finished(2500)
    assert sched.pushes == []


@pytest.mark.parametrize(
    ("push", "reason"),
    [
        (Push(force_world_n=(50.0, 50.0, 0.0), duration_s=0.5), "above the limit"),
        (Push(force_world_n=(0.0, 15.0, 0.0), duration_s=2.5), "duration"),
        (Push(force_world_n=(0.0, 15.0, 0.0), duration_s=0.5, start_s=0.05), "in the past"),
        (Push(force_world_n=(0.0, 15.0, 0.0), duration_s=0.5, start_s=100.0), "ahead"),
        (Push(force_world_n=(0.0, 15.0, 0.0), duration_s=0.5, start_s=1.2), "overlaps"),
    ],
)
def test_push_schedule_refuses_with_reasons(push: Push, reason: str) -> None:
    sched = PushSchedule(PushLimits(), physics_hz=1000)
    assert sched.request(Push(force_world_n=(0.0, 5.0, 0.0), duration_s=1.0, start_s=1.0), 0)
    ack = sched.request(push, 100)
    assert not ack.accepted and reason in ack.reason
    assert len(sched.pushes) == 1


def _envelope_on_arrays(bank: ServoBank, tau: FloatArray, vel: FloatArray) -> FloatArray:
    """The envelope written with numpy ufuncs over all joints at once (the same law)."""
    lim = bank.torque_limit_nm
    speed = np.abs(vel)
    if speed.max() <= (1.0 - SPEED_RAMP) * bank.speed_limit_rad_s:
        out: FloatArray = np.minimum(np.maximum(tau, -lim), lim)
        return out
    margin = (1.0 - speed / bank.speed_limit_rad_s) / SPEED_RAMP
    available = lim * np.minimum(np.maximum(margin, 0.0), 1.0)
    moving_up = vel >= 0.0
    upper = np.where(moving_up, available, lim)
    lower = np.where(moving_up, -lim, -available)
    clipped: FloatArray = np.minimum(np.maximum(tau, lower), upper)
    return clipped


def test_servo_law_on_floats_is_bit_identical_to_the_array_formula(params: RobotParams) -> None:
    bank = ServoBank(params.servo, kp_scale=1.07)
    rng = np.random.default_rng(0)
    v_max = bank.speed_limit_rad_s
    edges = np.array([0.0, -0.0, 0.9 * v_max, -0.9 * v_max, v_max, -v_max, 1.5 * v_max])
    for trial in range(3000):
        target = rng.uniform(-2.0, 2.0, 12)
        pos = target + rng.normal(0.0, 0.3 if trial % 2 else 0.03, 12)
        vel = rng.uniform(-1.2, 1.2, 12) * (v_max if trial % 3 else 0.85 * v_max)
        if trial % 5 == 0:
            vel[rng.integers(0, 12, 3)] = rng.choice(edges, 3)
        tau = bank.kp_nm_per_rad * (target - pos) - bank.kd_nm_s_per_rad * vel
        expect = _envelope_on_arrays(bank, tau, vel)
        got = np.array(bank.torques(target.tolist(), pos.tolist(), vel.tolist()))
        assert got.tobytes() == expect.tobytes(), trial
        assert bank.torque_nm(target, pos, vel).tobytes() == expect.tobytes()
        assert bank.limit(tau, vel).tobytes() == expect.tobytes()
