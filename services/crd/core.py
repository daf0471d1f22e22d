"""The crd service's pure core: RobotState -> CrdPrediction (no Zenoh, no I/O).

Per due state: forward kinematics of the measured joints (feet, props, CoM, inertia, BODY
frame), the 24-d per-leg features of :mod:`shared.features`, the lever arms d_i, then the numpy
network, which computes the prediction, the thrust Jacobian of the residual (forward-mode
through the network, for the MPC's linearisation) and ``feature_z`` in one pass. ``infer_us``
in the message is that pass (what ``crd_evaluate_us`` benchmarks); ``last_total_us`` also
includes the kinematics, the features and building the message.
"""

from __future__ import annotations

import time

import numpy as np

from services.crd.model import CrdModel
from shared.config.robot import RobotParams
from shared.features import contact_lever_arms, leg_features
from shared.messages import CrdPrediction, RobotState
from shared.robot import RobotModel


class CrdPredictor:
    """Builds the network inputs from a state and runs the network."""

    def __init__(
        self,
        model: RobotModel,
        params: RobotParams,
        inference: CrdModel,
        jacobian: bool = True,
    ) -> None:
        """``jacobian``: also compute ∂ω̇_res/∂f (CrdPrediction.residual_thrust_jacobian)."""
        self.model = model
        self.jacobian = jacobian
        self.inference = inference
        self._radius = params.contact.foot_radius_m
        self.last_total_us = 0.0

    def predict(self, state: RobotState) -> CrdPrediction:
        """The prediction for ``state`` (tick = state.tick)."""
        t0 = time.perf_counter()
        kin = self.model.kinematics(np.asarray(state.joint_pos_rad))
        features = leg_features(state, kin)
        lever = contact_lever_arms(state, kin, self._radius)
        inertia_inv = np.asarray(np.linalg.inv(kin.inertia_kg_m2), dtype=np.float64)
        t1 = time.perf_counter()
        ev = self.inference.evaluate(features, lever, inertia_inv, jacobian=self.jacobian)
        t2 = time.perf_counter()
        p = ev.prediction
        optional = (
            {}
            if ev.jacobian is None
            else {"residual_thrust_jacobian": tuple(ev.jacobian.ravel().tolist())}
        )
        pred = CrdPrediction(
            tick=state.tick,
            force_body_n=p.force_body_n,
            contact_prob=p.contact_prob,
            residual_ang_acc_rad_s2=p.residual_rad_s2,
            model_id=self.inference.model_id,
            infer_us=(t2 - t1) * 1e6,
            feature_z_max=ev.feature_z,
            **optional,
        )
        self.last_total_us = (time.perf_counter() - t0) * 1e6
        return pred
