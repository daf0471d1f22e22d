"""ThrustMpc on a simple plant: the residual's sign, the closed form, bounds, the side that fires.

The plant (``services.mpc.plant.AttitudePlant``) is a free body with the robot's stand-pose
M = I⁻¹ B_τ and a rotor-SPEED lag, so the MPC's model (a thrust lag) is close but not exact.
"""

from __future__ import annotations

import importlib.util
from functools import cache
from typing import Literal

import msgspec
import numpy as np
import numpy.typing as npt
import pytest

from services.mpc.condense import condense, unconstrained_solution
from services.mpc.controller import RobotThrustModel, ThrustMpc
from services.mpc.plant import AttitudePlant
from services.mpc.service import resolve_from_checkpoint
from shared.config import load_stack
from shared.config.mpc import MpcConfig, MpcCrdConfig, MpcSolverConfig, MpcWeights
from shared.config.robot import ThrusterParams, load_robot_params
from shared.robot import RobotModel

FloatArray = npt.NDArray[np.float64]
Backend = Literal["osqp", "proxsuite", "active_set"]
LEFT, RIGHT = [0, 2], [1, 3]  # FL, RL / FR, RR
NO_PROXSUITE = importlib.util.find_spec("proxsuite") is None
BACKENDS = [
    "osqp",
    "active_set",
    pytest.param("proxsuite", marks=pytest.mark.skipif(NO_PROXSUITE, reason="no proxsuite")),
]


@cache
def setup() -> tuple[RobotModel, ThrusterParams, FloatArray, float]:
    cfg = load_stack()
    params = load_robot_params(cfg.path(cfg.robot_model))
    model = RobotModel.load(params.urdf_path(cfg.path("")))
    stand = np.asarray(params.stand.joint_angles_rad, dtype=np.float64)
    return model, params.thruster, stand, params.contact.foot_radius_m


def free_body_m() -> FloatArray:
    model, th, stand, _ = setup()
    return RobotThrustModel(model, th, rotor_drag=True).acc_per_thrust(stand)


def stack_mpc() -> MpcConfig:
    """The stack's MPC settings, with those that name the checkpoint resolved (as the service)."""
    return resolve_from_checkpoint(load_stack()).mpc


def angular(cfg: MpcConfig) -> MpcConfig:
    """``cfg`` without the lateral velocity state: these tests drive an attitude-only plant."""
    return msgspec.structs.replace(
        cfg, weights=msgspec.structs.replace(cfg.weights, lateral_velocity=0.0)
    )


def make_mpc(
    cfg: MpcConfig | None = None, m: FloatArray | None = None, *, lateral: bool = False
) -> ThrustMpc:
    """ThrustMpc of ``cfg`` (default: the stack's), angular only unless ``lateral``."""
    _, th, _, _ = setup()
    cfg = stack_mpc() if cfg is None else cfg
    cfg = cfg if lateral else angular(cfg)
    m = free_body_m() if m is None else m
    return ThrustMpc(cfg, th.f_max_n, th.c_f_n_s2_per_rad2, th.time_constant_s, m)


def roll_after_residual(
    known: float, torque_nm: float = -2.0, t_s: float = 3.0, held: bool = True
) -> FloatArray:
    """Roll trajectory [rad] of the plant under a constant roll torque from 0.5 s on.

    The MPC is given ``known`` × the true residual ω̇_res (1: exact, 0: nominal, -1: flipped).
    ``held``: the MPC holds the residual over its horizon, the exact model of a constant
    torque; False: the shipped decay (``mpc.crd.residual_time_constant_s``).
    """
    _, th, _, _ = setup()
    m = free_body_m()
    model, _, stand, _ = setup()
    inertia = model.kinematics(stand).inertia_kg_m2
    residual = np.linalg.solve(inertia, np.array([torque_nm, 0.0, 0.0]))
    cfg = angular(stack_mpc())
    if held:
        crd = msgspec.structs.replace(cfg.crd, residual_time_constant_s=None)
        cfg = msgspec.structs.replace(cfg, crd=crd)
    mpc = make_mpc(cfg, m=m)
    plant = AttitudePlant(m, th.c_f_n_s2_per_rad2, th.time_constant_s)
    rolls = []
    for k in range(round(t_s / 0.01)):
        dist = residual if k * 0.01 >= 0.5 else np.zeros(3)
        out = mpc.solve(plant.theta, plant.omega, plant.thrust_n, m, known * dist)
        assert out.ok, out.status
        plant.step(out.thrust_n, 0.01, dist)
        rolls.append(plant.theta[0])
    return np.asarray(rolls)


def test_sign_residual_torque_is_cancelled_not_amplified() -> None:
    """A known -2 N·m roll torque (the left props can give 4.3 N·m): the MPC that is told
    cancels it; the nominal MPC only reacts to the roll it causes; the flipped one is worse."""
    known, nominal, flipped = (roll_after_residual(s) for s in (1.0, 0.0, -1.0))
    tail = slice(150, None)  # the last 1.5 s
    rms = {n: float(np.sqrt(np.mean(r[tail] ** 2))) for n, r in
           (("known", known), ("nominal", nominal), ("flipped", flipped))}  # fmt: skip
    # roll stays near the reference (the onset transient is the rotors spinning up from rest)
    assert np.abs(known[tail]).max() < 0.005, rms
    assert np.abs(known).max() < 0.6 * np.abs(nominal).max(), rms
    assert rms["known"] < 0.002, rms
    assert rms["known"] < 0.1 * rms["nominal"], rms  # clearly beats the nominal MPC
    assert rms["flipped"] > 1.5 * rms["nominal"], rms  # the wrong sign amplifies


def test_sign_with_the_shipped_residual_decay() -> None:
    """The shipped MPC lets the residual decay over its horizon (it re-reads it every solve):
    a constant torque is then answered less completely, but still in the right direction."""
    known, nominal, flipped = (roll_after_residual(s, held=False) for s in (1.0, 0.0, -1.0))
    tail = slice(150, None)
    rms = {n: float(np.sqrt(np.mean(r[tail] ** 2))) for n, r in
           (("known", known), ("nominal", nominal), ("flipped", flipped))}  # fmt: skip
    assert rms["known"] < 0.7 * rms["nominal"] < 0.7 * rms["flipped"], rms


@pytest.mark.parametrize("backend", BACKENDS)
def test_inactive_bounds_give_the_closed_form_solution(backend: Backend) -> None:
    """With every thrust strictly inside (0, f_max) the QP solution is -P⁻¹q."""
    base = angular(stack_mpc())
    cfg = MpcConfig(
        horizon_steps=base.horizon_steps, input_blocks=base.input_blocks,
        weights=MpcWeights(angle=(2000.0, 20.0, 0.0), rate=(20.0, 0.2, 0.2), thrust=1e-2,
                           thrust_rate=1e-3, thrust_bias_n=12.0),
        solver=MpcSolverConfig(backend=backend, eps_abs=1e-8, eps_rel=1e-8, max_iter=20000),
    )  # fmt: skip
    mpc = make_mpc(cfg)
    out = mpc.solve(np.array([-0.01, 0.005, 0.2]), np.array([-0.05, 0.02, 0.0]),
                    np.full(4, 12.0), free_body_m(), np.array([-1.0, 0.0, 0.0]))  # fmt: skip
    assert out.ok and mpc.last_inputs is not None
    closed = unconstrained_solution(condense(mpc.model, mpc.last_inputs))
    assert closed.min() > 1.0 and closed.max() < mpc.f_max_n - 1.0  # bounds inactive
    np.testing.assert_allclose(mpc.last_solution, closed, atol=1e-4)


@pytest.mark.parametrize("backend", BACKENDS)
def test_active_bounds_keep_thrust_in_range(backend: Backend) -> None:
    # The residual below must outlast a few steps so that it drives the props to both bounds;
    # 13 ms, not the shipped memory, keeps that independent of the shipped value.
    cfg = MpcConfig(input_blocks=load_stack().mpc.input_blocks,
                    solver=MpcSolverConfig(backend=backend),
                    crd=MpcCrdConfig(residual_time_constant_s=0.013))  # fmt: skip
    mpc = make_mpc(cfg)
    for roll in (-0.4, 0.4, 0.0):
        out = mpc.solve(np.array([roll, 0.0, 0.0]), np.array([-5.0 * np.sign(roll), 0, 0]),
                        np.zeros(4), free_body_m(), np.array([40.0, -3.0, 2.0]))  # fmt: skip
        assert out.ok, out.status
        v = mpc.last_solution
        assert v.min() >= 0.0 and v.max() <= mpc.f_max_n
        assert np.isclose(v.min(), 0.0, atol=1e-3) and np.isclose(v.max(), mpc.f_max_n, atol=1e-3)
        np.testing.assert_allclose(out.speed_rad_s**2 * mpc.c_f, out.thrust_n, rtol=1e-9)


def test_free_body_roll_left_is_answered_by_the_left_props() -> None:
    """Roll < 0 is left side down; about the CoM the left props (+y, below the CoM) lift it."""
    mpc = make_mpc()
    out = mpc.solve(np.array([-0.05, 0.0, 0.0]), np.zeros(3), np.zeros(4), free_body_m(),
                    np.zeros(3))  # fmt: skip
    assert out.ok
    assert out.thrust_n[LEFT].min() > 1.0 and out.thrust_n[RIGHT].max() < 1e-3
    out = mpc.solve(np.array([0.05, 0.0, 0.0]), np.zeros(3), np.zeros(4), free_body_m(),
                    np.zeros(3))  # fmt: skip
    assert out.thrust_n[RIGHT].min() > 1.0 and out.thrust_n[LEFT].max() < 1e-3


def test_on_its_feet_roll_left_is_answered_by_the_right_props() -> None:
    """Pinned at the feet (friction holds the lateral force at the ground, below the props),
    a left prop tips the robot further left, so the support model fires the RIGHT props."""
    model, th, stand, radius = setup()
    m = RobotThrustModel(model, th, True, "support", radius).acc_per_thrust(stand, (True,) * 4)
    mpc = make_mpc(m=m)
    out = mpc.solve(np.array([-0.05, 0.0, 0.0]), np.zeros(3), np.zeros(4), m, np.zeros(3))
    assert out.ok
    assert out.thrust_n[RIGHT].min() > 1.0 and out.thrust_n[LEFT].max() < 1e-3
    airborne = RobotThrustModel(model, th, True, "support", radius).acc_per_thrust(
        stand, (False,) * 4
    )
    np.testing.assert_allclose(airborne, free_body_m())  # no contact: the free body again


def test_nan_input_gives_zero_thrust_then_recovers() -> None:
    mpc = make_mpc()
    m = free_body_m()
    bad = mpc.solve(np.array([np.nan, 0, 0]), np.zeros(3), np.zeros(4), m, np.zeros(3))
    assert not bad.ok and bad.status == "nan_input" and not bad.thrust_n.any()
    bad = mpc.solve(np.zeros(3), np.zeros(3), np.zeros(4), m, np.array([0.0, np.inf, 0.0]))
    assert not bad.ok and not bad.thrust_n.any()
    good = mpc.solve(np.array([-0.05, 0, 0]), np.zeros(3), np.zeros(4), m, np.zeros(3))
    assert good.ok and good.thrust_n.max() > 0.0


def test_solver_failure_gives_zero_thrust() -> None:
    cfg = MpcConfig(solver=MpcSolverConfig(max_iter=1, check_termination=1, refine=False))
    mpc = make_mpc(cfg)
    out = mpc.solve(np.array([-0.3, 0, 0]), np.array([-3.0, 0, 0]), np.zeros(4),
                    free_body_m(), np.array([-20.0, 0, 0]))  # fmt: skip
    assert not out.ok and not out.thrust_n.any() and out.status != "solved"


def test_hessian_refresh_tolerance_skips_small_changes() -> None:
    base = angular(stack_mpc())
    cfg = MpcConfig(input_blocks=base.input_blocks,
                    solver=MpcSolverConfig(hessian_refresh_rel=0.05))  # fmt: skip
    mpc = make_mpc(cfg)
    m = free_body_m()
    args = (np.array([-0.02, 0, 0]), np.zeros(3), np.zeros(4))
    assert not mpc.solve(*args, m, np.zeros(3)).hessian_rebuilt  # set up with this M
    assert not mpc.solve(*args, m * 1.01, np.zeros(3)).hessian_rebuilt
    assert mpc.solve(*args, m * 1.2, np.zeros(3)).hessian_rebuilt


def test_swing_roll_scale_touches_only_the_swinging_legs_props_roll_entries() -> None:
    model, th, stand, radius = setup()
    trot = (True, False, False, True)  # FL and RR down
    plain = RobotThrustModel(model, th, True, "support", radius).acc_per_thrust(stand, trot)
    scaled = RobotThrustModel(model, th, True, "support", radius, swing_roll_scale=-0.5)
    m = scaled.acc_per_thrust(stand, trot)
    np.testing.assert_allclose(m[0, [1, 2]], -0.5 * plain[0, [1, 2]])
    np.testing.assert_array_equal(m[0, [0, 3]], plain[0, [0, 3]])
    np.testing.assert_array_equal(m[1:], plain[1:])
    all_down = RobotThrustModel(model, th, True, "support", radius).acc_per_thrust(stand)
    np.testing.assert_array_equal(scaled.acc_per_thrust(stand), all_down)  # None: all down


def test_lateral_velocity_weight_fires_the_props_that_brake_the_drift() -> None:
    """Level and still but drifting left (+y): the angular MPC does nothing, and with a
    lateral velocity weight it pushes right (Σ L_i f_i < 0), i.e. with the right props."""
    model, th, stand, _ = setup()
    lateral = RobotThrustModel(model, th, rotor_drag=True).lateral_acc_per_thrust(stand)
    assert np.all(lateral[LEFT] > 0.0) and np.all(lateral[RIGHT] < 0.0)  # props push outward
    base = angular(stack_mpc())
    thrusts = {}
    for q_v in (0.0, 200.0):
        cfg = msgspec.structs.replace(
            base, weights=msgspec.structs.replace(base.weights, lateral_velocity=q_v)
        )
        mpc = make_mpc(cfg, lateral=True)
        out = mpc.solve(
            np.zeros(3), np.zeros(3), np.zeros(4), free_body_m(), np.zeros(3),
            lateral_acc_per_thrust=lateral, lateral_vel_m_s=0.5,
        )  # fmt: skip
        assert out.ok
        thrusts[q_v] = out.thrust_n
    np.testing.assert_allclose(thrusts[0.0], 0.0, atol=1e-6)
    assert float(thrusts[200.0] @ lateral) < -0.1
    assert thrusts[200.0][RIGHT].sum() > thrusts[200.0][LEFT].sum()


def test_lateral_velocity_weight_without_its_row_is_a_wiring_error() -> None:
    base = angular(stack_mpc())
    cfg = msgspec.structs.replace(
        base, weights=msgspec.structs.replace(base.weights, lateral_velocity=1.0)
    )
    with pytest.raises(ValueError, match="lateral_acc_per_thrust"):
        make_mpc(cfg, lateral=True).solve(
            np.zeros(3), np.zeros(3), np.zeros(4), free_body_m(), np.zeros(3)
        )


@pytest.mark.parametrize("drag", [True, False])
def test_thrust_model_matches_shared_thrust_model_bit_for_bit(drag: bool) -> None:
    """RobotThrustModel's own M is shared.thrust_model's, to the bit, over random poses and
    contact patterns (none down included), about the CoM and the support."""
    from shared.thrust_model import ang_acc_per_thrust_about  # noqa: PLC0415

    robot, thruster, stand, _ = setup()
    rng = np.random.default_rng(2)
    for reference in ("com", "support"):
        model = RobotThrustModel(robot, thruster, drag, reference, 0.02)
        for i in range(200):
            q = stand + rng.normal(0.0, 0.4, 12)
            contact = None if i % 4 == 0 else tuple(bool(c) for c in rng.integers(0, 2, 4))
            kin = robot.kinematics(q)
            want = ang_acc_per_thrust_about(
                kin, reference, contact=contact, foot_radius_m=0.02,
                mass_kg=robot.total_mass_kg, drag_m=model.drag_m,
            )  # fmt: skip
            assert model.acc_per_thrust(q, contact).tobytes() == want.tobytes()
