"""The roll-authority floor: the learned J may weaken a prop's roll moment, not erase it."""

from __future__ import annotations

import numpy as np
import pytest

from services.mpc.loop import floor_roll_authority
from services.mpc.service import build_loop
from shared.config import ConfigError, load_stack
from shared.config.mpc import MpcCrdConfig
from tests.unit.crd_helpers import crd_prediction
from tests.unit.services.mpc.test_loop import one, state

# The support model's roll row at a trot stance (left props negative, right positive)
M = np.array([[-0.28, 0.28, -0.28, 0.28], [0.0, 0.0, 0.05, 0.1], [0.4, -0.4, -1.0, 1.0]])


def test_an_erased_roll_entry_is_raised_to_the_floor_and_nothing_else_moves() -> None:
    # prop RR's learned correction cancels its roll moment (the failing 30 N -y push);
    # FL's strengthens its moment (allowed); FR's flips its sign
    jac = np.array([[-0.10, -0.40, 0.05, -0.27], [0.3, -0.2, 0.1, 0.0], [0.5, 0.1, -0.2, 0.3]])
    out = floor_roll_authority(M, jac, 0.5)
    effective = (M + out)[0]
    np.testing.assert_allclose(effective, [-0.38, 0.14, -0.23, 0.14])
    np.testing.assert_array_equal(out[1:], jac[1:])  # pitch and yaw as they came
    assert (np.sign(effective) == np.sign(M[0])).all()


def test_a_jacobian_above_the_floor_is_returned_as_it_is() -> None:
    jac = np.full((3, 4), 0.01) * np.sign(M)
    assert floor_roll_authority(M, jac, 0.5) is jac
    # floor 0 only forbids a sign flip
    flipped = np.zeros((3, 4))
    flipped[0, 1] = -0.5
    out = floor_roll_authority(M, flipped, 0.0)
    assert (M + out)[0, 1] == pytest.approx(0.0)


def test_the_floor_is_a_fraction_set_from_the_command_line() -> None:
    assert MpcCrdConfig().roll_authority_floor is None
    cfg = load_stack(["mpc.crd.roll_authority_floor=0.5"])
    assert cfg.mpc.crd.roll_authority_floor == 0.5
    with pytest.raises(ConfigError, match="roll_authority_floor"):
        load_stack(["mpc.crd.roll_authority_floor=1.5"])


def _crd_answer(floor: str, jac_roll: list[float]) -> tuple[float, ...]:
    loop = build_loop(load_stack(["mpc.mode=crd", f"mpc.crd.roll_authority_floor={floor}"]))
    jac = np.zeros((3, 4))
    jac[0] = jac_roll
    loop.on_crd(crd_prediction(5, jac=jac, residual=(30.0, 0.0, 0.0)))
    thrust, diag = one(loop.on_state(state(5), 0.0))
    assert diag.mode_used == "crd"
    return thrust.thrust_n


def test_the_mpc_solves_with_the_floored_authority() -> None:
    """A J that erases every prop's roll moment, floored at 1, is the same as no J at all."""
    s = state(5)
    m = build_loop(load_stack(["mpc.mode=crd"])).acc_per_thrust(s, "crd")
    erase = (-m[0]).tolist()
    restored = _crd_answer("1.0", erase)
    assert restored == pytest.approx(_crd_answer("null", [0.0] * 4), abs=1e-9)
    assert _crd_answer("null", erase) != pytest.approx(restored, abs=1e-3)
