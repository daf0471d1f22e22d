"""crd mode's thrust linearisation and the collect-time excitation, through MpcLoop."""

from __future__ import annotations

import msgspec
import numpy as np
import pytest

from services.mpc.excitation import ThrustExcitation
from services.mpc.service import build_loop
from shared.config import ConfigError, load_stack
from shared.config.mpc import MpcExcitationConfig
from tests.unit.crd_helpers import crd_prediction
from tests.unit.services.mpc.test_loop import one, state


def thrust_for(jac: np.ndarray, linearize: bool) -> tuple[float, ...]:
    loop = build_loop(
        load_stack(["mpc.mode=crd", f"mpc.crd.linearize_thrust={str(linearize).lower()}"])
    )
    loop.on_crd(crd_prediction(5, jac=jac))
    thrust, diag = one(loop.on_state(state(5), 0.0))
    assert diag.mode_used == "crd" and diag.status == "solved"
    return thrust.thrust_n


def test_a_jacobian_that_cancels_the_props_roll_authority_changes_the_answer() -> None:
    # The state rolls left-down; without J the MPC answers with thrust. If the network says the
    # props' roll effect is cancelled by the contacts (J = -M on the roll row), the linearised
    # model has no roll authority left and thrust can only cost: it must do much less.
    loop = build_loop(load_stack(["mpc.mode=crd"]))
    s = state(5)
    m = loop.acc_per_thrust(s, "crd")
    jac = np.zeros((3, 4))
    jac[0] = -m[0]
    plain = thrust_for(jac, linearize=False)
    cancelled = thrust_for(jac, linearize=True)
    assert sum(plain) > 1.0
    assert sum(cancelled) < 0.2 * sum(plain), (plain, cancelled)
    assert thrust_for(np.zeros((3, 4)), linearize=True) == plain  # J = 0: the same problem


def test_excitation_is_a_function_of_seed_and_hold_interval() -> None:
    cfg = MpcExcitationConfig(std_n=4.0, hold_s=0.05, seed=7)
    a, b = ThrustExcitation(cfg, 0.002, 30.0), ThrustExcitation(cfg, 0.002, 30.0)
    assert a.hold_ticks == 25
    np.testing.assert_array_equal(a.noise(0), a.noise(24))
    assert not np.array_equal(a.noise(24), a.noise(25))
    np.testing.assert_array_equal(a.noise(60), b.noise(60))  # same seed, any query order
    other = ThrustExcitation(msgspec.structs.replace(cfg, seed=8), 0.002, 30.0)
    assert not np.array_equal(a.noise(60), other.noise(60))
    out = a.apply(3, np.array([0.0, 30.0, 10.0, 10.0]))
    assert (out >= 0.0).all() and (out <= 30.0).all()
    spread = np.std([a.noise(25 * k) for k in range(400)])
    assert 3.0 < spread < 5.0


def test_excitation_reaches_the_published_command_and_is_off_by_default() -> None:
    plain = build_loop(load_stack(["mpc.mode=nominal"]))
    excited = build_loop(load_stack(["mpc.mode=nominal", "mpc.excitation.std_n=4.0"]))
    t0, _ = one(plain.on_state(state(5), 0.0))
    t1, d1 = one(excited.on_state(state(5), 0.0))
    assert t1.thrust_n != t0.thrust_n and d1.thrust_n == t1.thrust_n
    expected = np.clip(np.asarray(t0.thrust_n) + excited.excitation.noise(5), 0.0, 1e9)
    np.testing.assert_allclose(t1.thrust_n, np.minimum(expected, excited.mpc.f_max_n))
    none = build_loop(load_stack(["mpc.mode=none", "mpc.excitation.std_n=4.0"]))
    assert one(none.on_state(state(5), 0.0))[0].thrust_n == (0.0,) * 4


def test_the_jacobian_is_low_passed_across_solves() -> None:
    """With a J time constant the second solve uses a blend of the first J and its own."""
    m_roll = np.zeros((3, 4))
    m_roll[0] = [1.0, -1.0, 1.0, -1.0]
    cfg = ["mpc.mode=crd", "mpc.crd.jacobian_time_constant_s=0.05"]
    loop = build_loop(load_stack(cfg))
    loop.on_crd(crd_prediction(5, jac=np.zeros((3, 4))))
    one(loop.on_state(state(5), 0.0))
    loop.on_crd(crd_prediction(10, jac=m_roll))
    one(loop.on_state(state(10), 0.0))
    a = np.exp(-loop.cfg.mpc.dt_s / 0.05)
    assert loop.last_jacobian is not None
    np.testing.assert_allclose(loop.last_jacobian, (1.0 - a) * m_roll)
    raw = build_loop(load_stack([*cfg[:1], "mpc.crd.jacobian_time_constant_s=null"]))
    raw.on_crd(crd_prediction(5, jac=np.zeros((3, 4))))
    one(raw.on_state(state(5), 0.0))
    raw.on_crd(crd_prediction(10, jac=m_roll))
    one(raw.on_state(state(10), 0.0))
    np.testing.assert_allclose(raw.last_jacobian, m_roll)  # type: ignore[arg-type]


def test_jacobian_axes_keep_only_the_named_rows_of_j() -> None:
    """Without roll in ``mpc.crd.jacobian_axes`` a J on the roll row changes nothing; a J on
    the yaw row still does."""

    def answer(axes: str, row: int) -> tuple[float, ...]:
        loop = build_loop(load_stack(["mpc.mode=crd", f"mpc.crd.jacobian_axes={axes}"]))
        jac = np.zeros((3, 4))
        jac[row] = [-0.3, 0.3, -0.3, 0.3]
        loop.on_crd(crd_prediction(5, jac=jac, residual=(30.0, 0.0, 0.0)))
        thrust, diag = one(loop.on_state(state(5), 0.0))
        assert diag.mode_used == "crd"
        return thrust.thrust_n

    def no_j() -> tuple[float, ...]:
        loop = build_loop(load_stack(["mpc.mode=crd"]))
        loop.on_crd(crd_prediction(5, jac=np.zeros((3, 4)), residual=(30.0, 0.0, 0.0)))
        return one(loop.on_state(state(5), 0.0))[0].thrust_n

    assert answer("[pitch, yaw]", 0) == no_j()
    assert answer("[roll, pitch, yaw]", 0) != no_j()
    assert answer("[pitch, yaw]", 2) != no_j()
    with pytest.raises(ConfigError, match="jacobian_axes"):
        load_stack(["mpc.crd.jacobian_axes=[roll, roll]"])
