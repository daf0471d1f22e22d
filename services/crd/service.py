"""The crd service: on every due RobotState, publish the CRD prediction for that tick.

Due = ``tick % rates.control_per_mpc == 0`` (the MPC's ticks), the only states on ``STATE_MPC``,
the key it reads (the check stays for any other publisher). In lockstep the MPC waits for
crd(k) before it solves; when the plant resends state(k) the cached prediction is sent again.
A missing or incompatible checkpoint fails at startup with a message saying how to make one.
"""

from __future__ import annotations

import logging
from collections import deque
from pathlib import Path

import numpy as np

from services.crd.core import CrdPredictor
from services.crd.model import open_inference
from shared.crd_checkpoint import load_checkpoint, resolve_checkpoint_path
from shared.messages import CrdPrediction, RobotState
from shared.robot import load_robot
from shared.runtime import ServiceBase, ServiceContext
from shared.topics import CRD_PREDICTION, STATE_MPC

log = logging.getLogger(__name__)


class CrdService(ServiceBase):
    """Subscribes to state, publishes CrdPrediction at the MPC rate."""

    def __init__(self, ctx: ServiceContext) -> None:
        super().__init__(ctx)
        cfg = ctx.cfg
        path = resolve_checkpoint_path(cfg.crd.checkpoint, Path(cfg.configs_dir))
        ckpt = load_checkpoint(path)
        model, params = load_robot(cfg)
        self._core = CrdPredictor(model, params, open_inference(ckpt))
        drag = ckpt.meta.nominal.rotor_drag if ckpt.meta.nominal else None
        mpc_drag = getattr(getattr(cfg.mpc, "model", None), "rotor_drag", None)
        if drag is not None and mpc_drag is not None and drag != mpc_drag:
            log.warning(
                "checkpoint residual is relative to a nominal model with rotor_drag=%s, "
                "the MPC uses rotor_drag=%s: the residual double-counts or misses the drag",
                drag,
                mpc_drag,
            )
        data_cfg = ckpt.meta.config.data if ckpt.meta.config else None  # crd.data it trained with
        trained_ref = data_cfg.moment_reference if data_cfg else "com"  # untrained: the CoM
        if trained_ref != cfg.mpc.crd.moment_reference:
            log.warning(
                "checkpoint residual is relative to the %r nominal thrust model, the MPC's crd "
                "mode uses %r (mpc.crd.moment_reference): set them equal",
                trained_ref,
                cfg.mpc.crd.moment_reference,
            )
        trained_contacts = (data_cfg and data_cfg.nominal_contacts) or "ground_truth"  # older
        predicted = cfg.mpc.crd.contacts == "predicted"  # the head stands in for ground truth
        mpc_contacts = "ground_truth" if predicted else cfg.mpc.model.contacts
        if trained_contacts != mpc_contacts:
            log.warning(
                "checkpoint residual is relative to a nominal on %r contacts, the MPC's crd "
                "mode stands on %r (mpc.model.contacts, mpc.crd.contacts)",
                trained_contacts,
                mpc_contacts,
            )
        self._every = cfg.rates.control_per_mpc
        self._pub = ctx.bus.publisher(CRD_PREDICTION)
        self._last: CrdPrediction | None = None
        self._infer_us: deque[float] = deque(maxlen=1000)
        self._total_us: deque[float] = deque(maxlen=1000)
        self.predictions = 0
        self.resent = 0
        log.info("loaded CRD model %s from %s", ckpt.model_id, path)
        ctx.bus.subscribe(STATE_MPC, self._on_state, lock=ctx.lock)  # due ticks only

    def _on_state(self, state: RobotState) -> None:
        if state.tick % self._every:
            return
        if self._last is not None and self._last.tick == state.tick:
            self._pub.put(self._last)  # lockstep resend of state(k): answer again
            self.resent += 1
            return
        with self.ctx.handling():
            pred = self._core.predict(state)
            self._pub.put(pred)
        self._last = pred
        self.predictions += 1
        self._infer_us.append(pred.infer_us)
        self._total_us.append(self._core.last_total_us)

    def health_extra(self) -> dict[str, float]:
        """Prediction count, network and whole-prediction time (p50, µs), last residual."""
        out = {"predictions": float(self.predictions), "resent": float(self.resent)}
        if self._infer_us:
            out["infer_us_p50"] = float(np.median(self._infer_us))
            out["predict_us_p50"] = float(np.median(self._total_us))
        if self._last is not None:
            out["residual_roll_rad_s2"] = self._last.residual_ang_acc_rad_s2[0]
        return out
