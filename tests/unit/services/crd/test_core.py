"""The crd service's core: a RobotState in, the CrdPrediction for that tick out."""

from __future__ import annotations

import numpy as np

from services.crd.core import CrdPredictor
from services.crd.infer import CrdInference
from shared.crd_checkpoint import random_checkpoint
from shared.features import contact_lever_arms, leg_features
from tests.unit.crd_helpers import random_state, robot


def test_prediction_for_the_state_tick_equals_the_network_on_its_features() -> None:
    model, params = robot()
    inf = CrdInference(random_checkpoint(seed=3))
    core = CrdPredictor(model, params, inf)
    state = random_state(np.random.default_rng(0), tick=35)
    pred = core.predict(state)
    assert pred.tick == 35 and pred.model_id == "random-shared-s3"
    kin = model.kinematics(np.asarray(state.joint_pos_rad))
    args = (
        leg_features(state, kin),
        contact_lever_arms(state, kin, params.contact.foot_radius_m),
        np.linalg.inv(kin.inertia_kg_m2),
    )
    ref = inf.predict(*args)
    jac = inf.thrust_jacobian(*args)
    assert pred.residual_thrust_jacobian == tuple(jac.ravel().tolist())  # (3, 4) row-major
    assert np.abs(jac).max() > 0.0
    assert pred.residual_ang_acc_rad_s2 == ref.residual_rad_s2
    assert pred.force_body_n == ref.force_body_n and len(pred.force_body_n) == 12
    assert all(0.0 <= c <= 1.0 for c in pred.contact_prob)
    assert 0.0 < pred.infer_us < core.last_total_us


def test_the_jacobian_can_be_switched_off() -> None:
    model, params = robot()
    core = CrdPredictor(model, params, CrdInference(random_checkpoint(seed=3)), jacobian=False)
    pred = core.predict(random_state(np.random.default_rng(0), tick=1))
    assert pred.residual_thrust_jacobian == (0.0,) * 12
