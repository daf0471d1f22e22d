"""The PyBullet plant without Zenoh: standing, thrust torques, pushes, ground truth, determinism.

Momentum checks use Pinocchio's centroidal momentum of PyBullet's state: whatever forces act
inside the robot (servos, joint limits), the rate of the total linear and angular momentum equals
the EXTERNAL force and the external torque about the CoM. That measures what the plant really
applied (thrust, push, contacts) without trusting its own bookkeeping.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator

import msgspec
import numpy as np
import numpy.typing as npt
import pinocchio as pin
import pybullet as p
import pytest

from services.sim.plant import Plant
from services.sim.readout import base_state, joint_state
from shared.config import StackConfig, load_stack
from shared.layout import JOINT_NAMES, LEG_SIDE, N_LEGS
from shared.messages import Push, RobotState
from shared.robot import RobotModel

FloatArray = npt.NDArray[np.float64]
G = 9.81


def _plant(*overrides: str) -> Plant:
    return Plant(load_stack(list(overrides)))


@pytest.fixture(scope="module")
def standing() -> Iterator[tuple[Plant, list[RobotState]]]:
    """A plant that stood 10 s with no commands (the stand pose held, thrust 0)."""
    plant = _plant()
    states = [plant.state]
    zero = np.zeros(4)
    for _ in range(round(10.0 * plant.control_hz)):
        states.append(plant.step(plant.stand_rad, zero))
    yield plant, states
    plant.close()


class Momentum:
    """Total linear and angular momentum (about the CoM, world axes) of a plant's robot."""

    def __init__(self, plant: Plant) -> None:
        self.plant = plant
        self.model = RobotModel.load(plant.urdf)
        pm = self.model.pinocchio_model
        self._pm, self._pd = pm, pm.createData()
        self._iq = [pm.idx_qs[pm.getJointId(n)] for n in JOINT_NAMES]
        self._iv = [pm.idx_vs[pm.getJointId(n)] for n in JOINT_NAMES]

    def __call__(self) -> tuple[FloatArray, FloatArray]:
        pos, quat, rot, lin, omega_b = base_state(self.plant.world)
        q12, qd12 = joint_state(self.plant.world)
        q, v = np.zeros(self._pm.nq), np.zeros(self._pm.nv)
        q[:3], q[3:7], q[self._iq] = pos, quat, q12
        v[:3], v[3:6], v[self._iv] = rot.T @ lin, omega_b, qd12
        pin.computeCentroidalMomentum(self._pm, self._pd, q, v)
        return np.array(self._pd.hg.linear), np.array(self._pd.hg.angular)


def _lift(plant: Plant, height_m: float, q12: FloatArray) -> None:
    """Put the robot at rest ``height_m`` up (no ground contact), joints at ``q12``."""
    w = plant.world
    pos, orn = p.getBasePositionAndOrientation(w.robot, physicsClientId=w.client)
    p.resetBasePositionAndOrientation(w.robot, (pos[0], pos[1], height_m), orn, w.client)
    p.resetBaseVelocity(w.robot, (0, 0, 0), (0, 0, 0), physicsClientId=w.client)
    for jid, angle in zip(w.joint_ids, q12, strict=True):
        p.resetJointState(w.robot, jid, float(angle), 0.0, physicsClientId=w.client)


# ------------------------------------------------------------------------------ standing


def test_world_mass_matches_the_robot_params() -> None:
    plant = _plant("sim.settle_s=0", "sim.domain.mass_scale=[1.1, 1.1]")
    try:
        assert plant.world.total_mass_kg == pytest.approx(1.1 * plant.params.total_mass_kg)
    finally:
        plant.close()


def test_standing_10s_height_steady_and_normal_forces_carry_the_weight(
    standing: tuple[Plant, list[RobotState]],
) -> None:
    plant, states = standing
    z = np.array([s.base_pos_m[2] for s in states])
    assert np.ptp(z) < 1e-3  # steady: the whole 10 s within 1 mm
    assert abs(z.mean() - plant.params.stand.base_height_m) < 0.02  # servo sag only
    mg = plant.world.total_mass_kg * G
    for s in states:
        assert s.foot_contact == (True,) * N_LEGS
        assert s.foot_force_world_n is not None
        fz = np.array(s.foot_force_world_n).reshape(N_LEGS, 3)[:, 2].sum()
        assert fz == pytest.approx(mg, rel=0.02)
    rpy = np.array([s.base_rpy_rad for s in states])
    assert np.abs(rpy[:, :2]).max() < 0.02  # level within ~1 deg
    assert all(s.thrust_n == (0.0,) * 4 for s in states)


def test_standing_state_fields_are_consistent(standing: tuple[Plant, list[RobotState]]) -> None:
    plant, states = standing
    model = RobotModel.load(plant.urdf)
    last = states[-1]
    feet = model.foot_positions_body(np.array(last.joint_pos_rad))
    np.testing.assert_allclose(np.array(last.foot_pos_body_m).reshape(4, 3), feet, atol=1e-6)
    assert [s.tick for s in states] == list(range(len(states)))
    assert last.t_s == pytest.approx(10.0)
    assert last.joint_cmd_age_ticks == -1 and last.thrust_cmd_age_ticks == -1
    # ground-truth angular acceleration: the mean over each period of the body rate's change
    for prev, cur in itertools.pairwise(states[100:111]):
        assert cur.base_ang_acc_rad_s2 is not None
        expect = (np.array(cur.base_ang_vel_rad_s) - prev.base_ang_vel_rad_s) * plant.control_hz
        np.testing.assert_allclose(cur.base_ang_acc_rad_s2, expect, atol=1e-9)


# ------------------------------------------------------------------------------ thrust


@pytest.mark.parametrize("pose", ["stand", "abducted"])
def test_each_prop_alone_gives_the_torque_r_cross_f_predicts(pose: str) -> None:
    """Zero gravity, robot at rest in the air: one prop at 10 N; the measured external torque
    about the CoM (rate of angular momentum) against r_i x f e_i + drag from RobotModel."""
    plant = _plant("sim.settle_s=0", "sim.gravity_m_s2=0")
    momentum = Momentum(plant)
    th = plant.params.thruster
    q = plant.stand_rad.copy()
    if pose == "abducted":  # the hip frontal joints turn the prop axes out of the y axis
        q[0::3] = [0.3, -0.25, 0.2, -0.35]
        q[1::3] += 0.2
    period_s = 1.0 / plant.control_hz
    try:
        for leg in range(N_LEGS):
            _lift(plant, 1.0, q)
            lin0, ang0 = momentum()
            rot0 = base_state(plant.world)[2]
            speed = np.zeros(4)
            speed[leg] = th.speed_rad_s(10.0)
            plant.thrusters.set_speed(speed)
            state = plant.step(q, speed)
            assert state.thrust_n[leg] == pytest.approx(10.0)
            lin1, ang1 = momentum()
            torque_b = rot0.T @ (ang1 - ang0) / period_s
            force_b = rot0.T @ (lin1 - lin0) / period_s
            kin = momentum.model.kinematics(q)
            e = kin.prop_axes[leg]
            predicted = np.cross(kin.props_m[leg] - kin.com_m, 10.0 * e)
            predicted -= th.spin_direction[leg] * th.c_tau_m * 10.0 * e
            np.testing.assert_allclose(force_b, 10.0 * e, atol=0.05)
            assert torque_b[0] == pytest.approx(predicted[0], rel=0.05)  # roll
            assert np.linalg.norm(torque_b - predicted) < 0.05 * np.linalg.norm(predicted)
            assert np.sign(torque_b[0]) == LEG_SIDE[leg]  # left props roll left side up
    finally:
        plant.close()


def test_thrust_follows_a_first_order_lag_and_is_clamped() -> None:
    plant = _plant("sim.settle_s=0")
    th = plant.params.thruster
    try:
        plant.step(plant.stand_rad, np.full(4, 10 * th.v_max_rad_s))  # clamped to v_max
        taus = round(th.time_constant_s * plant.control_hz)
        for _ in range(taus - 1):
            state = plant.step(plant.stand_rad, np.full(4, 10 * th.v_max_rad_s))
        v = np.array(state.prop_speed_rad_s)
        np.testing.assert_allclose(v, th.v_max_rad_s * (1 - np.exp(-1.0)), rtol=1e-6)
        for _ in range(20 * taus):
            state = plant.step(plant.stand_rad, np.full(4, 10 * th.v_max_rad_s))
        np.testing.assert_allclose(state.thrust_n, th.f_max_n, rtol=1e-4)  # c_f v_max² = f_max
    finally:
        plant.close()


# ------------------------------------------------------------------------------ pushes


def test_a_15n_push_along_y_moves_the_base_toward_y_and_contacts_balance_momentum() -> None:
    plant = _plant()
    momentum = Momentum(plant)
    mass = plant.world.total_mass_kg
    try:
        y0 = plant.state.base_pos_m[1]
        ack = plant.request_push(Push(force_world_n=(0.0, 15.0, 0.0), duration_s=0.5))
        assert ack.accepted, ack.reason
        for _ in range(round(0.25 * plant.control_hz)):
            lin0, _ = momentum()
            state = plant.step(plant.stand_rad, np.zeros(4))
            lin1, _ = momentum()
            assert state.push_force_world_n == (0.0, 15.0, 0.0)
            assert state.foot_force_world_n is not None
            contact = np.array(state.foot_force_world_n).reshape(4, 3).sum(axis=0)
            external = contact + state.push_force_world_n + np.array([0.0, 0.0, -mass * G])
            np.testing.assert_allclose((lin1 - lin0) * plant.control_hz, external, atol=0.05)
        assert contact[1] < -1.0  # friction resists the push
        assert plant.state.base_pos_m[1] - y0 > 0.005
    finally:
        plant.close()


def test_pushes_outside_the_limits_are_refused_with_a_reason() -> None:
    plant = _plant("sim.settle_s=0")
    try:
        too_strong = plant.request_push(Push(force_world_n=(0.0, 61.0, 0.0), duration_s=0.5))
        assert not too_strong.accepted and "above the limit 60 N" in too_strong.reason
        too_long = plant.request_push(Push(force_world_n=(0.0, 15.0, 0.0), duration_s=3.0))
        assert not too_long.accepted and "duration" in too_long.reason
        for _ in range(20):
            state = plant.step(plant.stand_rad, np.zeros(4))
            assert state.push_force_world_n == (0.0, 0.0, 0.0)
    finally:
        plant.close()


def test_scenario_pushes_are_applied_at_their_time() -> None:
    push = "scenario.pushes=[{start_s: 0.1, duration_s: 0.05, force_n: [0, -20, 0]}]"
    plant = _plant("sim.settle_s=0", push)
    try:
        forces = [plant.step(plant.stand_rad, np.zeros(4)).push_force_world_n for _ in range(100)]
        active = [k + 1 for k, f in enumerate(forces) if f != (0.0, 0.0, 0.0)]
        assert active == list(range(51, 76))  # steps [100, 150) end ticks 51..75
        with pytest.raises(ValueError, match=r"scenario.pushes\[0\] refused"):
            _plant("sim.settle_s=0", push.replace("-20", "-200"))
    finally:
        plant.close()


# ------------------------------------------------------------------------------ determinism


def _run(cfg: StackConfig, ticks: int) -> list[bytes]:
    plant = Plant(cfg)
    try:
        out = [msgspec.json.encode(plant.state)]
        for k in range(ticks):
            q = plant.stand_rad + 0.1 * np.sin(0.05 * k)
            out.append(msgspec.json.encode(plant.step(q, np.full(4, 200.0))))
        return out
    finally:
        plant.close()


def test_same_seed_same_states_and_reset_equals_a_fresh_plant() -> None:
    cfg = load_stack(
        [
            "sim.settle_s=0.2",
            "sim.seed=3",
            "sim.domain.mass_scale=[0.9, 1.1]",
            "sim.domain.init_xy_offset_m=[[-0.1, 0.1], [-0.1, 0.1]]",
        ]
    )
    first, second = _run(cfg, 200), _run(cfg, 200)
    assert first == second
    other = _run(msgspec.structs.replace(cfg, sim=msgspec.structs.replace(cfg.sim, seed=4)), 5)
    assert other[0] != first[0]
    plant = Plant(cfg)
    try:
        for _ in range(50):
            plant.step(plant.stand_rad, np.zeros(4))
        assert msgspec.json.encode(plant.reset(3)) == first[0]
    finally:
        plant.close()


# ------------------------------------------------------------------------------ commands


def test_latency_ticks_delay_the_joint_targets_and_estop_cuts_thrust_at_once() -> None:
    plant = _plant("sim.settle_s=0.2", "sim.domain.latency_ticks=[3, 3]")
    try:
        target = plant.stand_rad + 0.2
        torques = [plant.step(target, np.zeros(4)).joint_torque_nm[1] for _ in range(5)]
        stand_torque = abs(torques[0])
        assert all(abs(t) < stand_torque + 1.0 for t in torques[:3])  # still the old target
        assert torques[3] > stand_torque + 5.0  # 0.2 rad x 35 N m/rad arrives at tick 4
        speed = np.full(4, 300.0)
        for _ in range(10):
            state = plant.step(plant.stand_rad, speed)
        assert min(state.thrust_n) > 0.0
        state = plant.step(plant.stand_rad, speed, estop=True)
        assert state.estop and state.prop_speed_rad_s < (300.0,) * 4
        assert plant.thrusters.speed_cmd_rad_s.tolist() == [0.0] * 4  # no delay on the cut
    finally:
        plant.close()
