"""The MPC's support model stands on the feet ``mpc.model.contacts`` names, never on the sim's
ground truth unless asked: the robot has no contact sensor, so a controller that reads
RobotState.foot_contact cannot run on it."""

from __future__ import annotations

import msgspec
import numpy as np
import pytest

from services.mpc.service import build_loop
from shared.config import load_stack
from tests.unit.services.mpc.test_loop import crd, one, state

# Only the left feet down (the body tipping onto one side). A trot's diagonal pair stands on the
# same point as all four feet at the stand pose, so it would not tell the two sources apart.
LIFTED = (True, False, True, False)


@pytest.mark.parametrize("mode", ["nominal", "crd"])
def test_all_down_ignores_the_ground_truth_contacts(mode: str) -> None:
    loop = build_loop(load_stack([f"mpc.mode={mode}"]))
    down, lifted = state(5), msgspec.structs.replace(state(5), foot_contact=LIFTED)
    m = loop.acc_per_thrust(lifted, mode)  # type: ignore[arg-type]
    np.testing.assert_array_equal(m, loop.acc_per_thrust(down, mode))  # type: ignore[arg-type]
    q = np.asarray(down.joint_pos_rad)
    np.testing.assert_array_equal(m, loop.thrust_models[mode].acc_per_thrust(q, None))  # type: ignore[index]


def test_ground_truth_contacts_move_the_support_and_the_answer() -> None:
    cfg = ["mpc.model.contacts=ground_truth"]
    truth, blind = build_loop(load_stack(cfg)), build_loop(load_stack())
    lifted = msgspec.structs.replace(state(5), foot_contact=LIFTED)
    assert not np.allclose(
        truth.acc_per_thrust(lifted, "nominal"), blind.acc_per_thrust(lifted, "nominal")
    )
    thrust_truth, _ = one(truth.on_state(lifted, 0.0))
    thrust_blind, _ = one(blind.on_state(lifted, 0.0))
    assert thrust_truth.thrust_n != pytest.approx(thrust_blind.thrust_n, abs=1e-6)


def test_predicted_contacts_are_the_networks_own() -> None:
    """``mpc.crd.contacts: predicted``: the crd mode's M stands on the feet the contact head says
    are down (p >= 0.5), whatever the sim's ground truth says; the nominal mode stays blind."""
    loop = build_loop(load_stack(["mpc.mode=crd", "mpc.crd.contacts=predicted"]))
    pred = msgspec.structs.replace(crd(5), contact_prob=(0.9, 0.2, 0.6, 0.4))
    down = state(5)  # ground truth: every foot down
    q = np.asarray(down.joint_pos_rad)
    np.testing.assert_array_equal(
        loop.acc_per_thrust(down, "crd", pred),
        loop.thrust_models["crd"].acc_per_thrust(q, LIFTED),
    )
    assert not np.allclose(loop.acc_per_thrust(down, "crd", pred), loop.acc_per_thrust(down, "crd"))
    np.testing.assert_array_equal(
        loop.acc_per_thrust(down, "nominal", pred), loop.thrust_models["nominal"].acc_per_thrust(q)
    )
