"""The mpc service shell: RobotState / CrdPrediction / mode / e-stop in, thrust + diagnostics out.

It reads the state on ``STATE_MPC`` (the plant's MPC ticks only, not every control tick).

All logic lives in ``services.mpc.loop.MpcLoop`` (pure); this shell builds it from the stack
config, registers the handlers under ``ctx.lock`` (so the core runs single-threaded), times them
with ``ctx.handling()``, and publishes each reply: the ThrustCommand first (the plant waits for
it in lockstep), then the MpcDiagnostics. ``run`` polls every 20 ms for lockstep states whose
CRD prediction never came (``MpcLoop.expire``).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Literal

import msgspec
import numpy as np

from services.mpc.controller import RobotThrustModel, ThrustMpc
from services.mpc.loop import MpcLoop, Reply
from shared.config.robot import load_robot_params
from shared.config.stack import StackConfig
from shared.crd_checkpoint import CheckpointError, load_checkpoint, resolve_checkpoint_path
from shared.messages import ControllerMode, CrdPrediction, EStop, ModeCommand, RobotState
from shared.robot import RobotModel
from shared.runtime import ServiceBase, ServiceContext
from shared.topics import (
    CMD_THRUST,
    CONTROL_MODE,
    CRD_PREDICTION,
    MPC_DIAGNOSTICS,
    STATE_MPC,
)

_EXPIRE_POLL_S = 0.02


def resolve_from_checkpoint(cfg: StackConfig) -> StackConfig:
    """``cfg`` with every ``mpc.crd`` setting that says ``checkpoint`` replaced by the value
    ``thrustwalk train`` stored in ``crd.checkpoint`` (``meta["mpc"]``, thrustwalk/learn/calibrate.py).

    The trust region and the residual's memory belong to the model that runs: taken from the
    checkpoint they cannot go stale when ``crd.checkpoint`` points at another model. Raises
    :class:`CheckpointError` when the checkpoint is missing or was made without them.
    """
    crd = cfg.mpc.crd
    if not crd.from_checkpoint:
        return cfg
    path = resolve_checkpoint_path(cfg.crd.checkpoint, Path(cfg.configs_dir))
    stored = load_checkpoint(path).meta.mpc
    if not stored:
        raise CheckpointError(
            f"{path} has no MPC calibration (made before it was stored): retrain it with "
            "`thrustwalk train` / `thrustwalk ensemble`, which store it, or give mpc.crd.trust_z "
            "and mpc.crd.residual_time_constant_s as numbers"
        )
    fields, calibration = msgspec.to_builtins(crd), msgspec.to_builtins(stored)
    for name in ("trust_z", "residual_time_constant_s"):
        if fields[name] == "checkpoint":
            fields[name] = calibration[name]  # loading has checked that both are there
    try:
        resolved = msgspec.convert(fields, type(crd))
    except msgspec.ValidationError as err:
        raise CheckpointError(f"{path}: bad MPC calibration in its metadata ({err})") from err
    return msgspec.structs.replace(cfg, mpc=msgspec.structs.replace(cfg.mpc, crd=resolved))


def build_loop(cfg: StackConfig) -> MpcLoop:
    """The pure core for ``cfg``: robot model, thrust models, MPC set up at the stand pose.

    ``mpc.crd`` settings that name the checkpoint are resolved first (:func:`resolve_from_checkpoint`).
    """
    cfg = resolve_from_checkpoint(cfg)
    params = load_robot_params(cfg.path(cfg.robot_model))
    robot = RobotModel.load(params.urdf_path(Path(cfg.configs_dir)))
    th = params.thruster

    def thrust_model(reference: Literal["com", "support"]) -> RobotThrustModel:
        return RobotThrustModel(
            robot,
            th,
            cfg.mpc.model.rotor_drag,
            reference,
            params.contact.foot_radius_m,
            swing_roll_scale=cfg.mpc.model.swing_roll_scale,
        )

    models: dict[ControllerMode, RobotThrustModel] = {
        "nominal": thrust_model(cfg.mpc.model.moment_reference),
        "crd": thrust_model(cfg.mpc.crd.moment_reference),
    }
    stand = np.asarray(params.stand.joint_angles_rad, dtype=np.float64)
    m_stand = models["nominal"].acc_per_thrust(stand)

    def mpc(mode: ControllerMode) -> ThrustMpc:
        return ThrustMpc(
            cfg.mpc.for_mode(mode), th.f_max_n, th.c_f_n_s2_per_rad2, th.time_constant_s, m_stand
        )

    nominal = mpc("nominal")
    # one MPC (and one warm start) for both unless the crd mode has weights of its own
    crd = nominal if cfg.mpc.for_mode("crd") is cfg.mpc else mpc("crd")
    mpcs: dict[ControllerMode, ThrustMpc] = {"nominal": nominal, "crd": crd}
    return MpcLoop(cfg, models, mpcs)


class MpcService(ServiceBase):
    """Thrust MPC on the bus (see the module docstring)."""

    def __init__(self, ctx: ServiceContext) -> None:
        """Build the core, declare publishers, subscribe."""
        super().__init__(ctx)
        self.loop = build_loop(ctx.cfg)
        bus, lock = ctx.bus, ctx.lock
        self._thrust = bus.publisher(CMD_THRUST)
        self._diag = bus.publisher(MPC_DIAGNOSTICS)
        bus.subscribe(STATE_MPC, self._on_state, lock=lock)  # the due ticks only
        bus.subscribe(CRD_PREDICTION, self._on_crd, lock=lock)
        bus.subscribe(CONTROL_MODE, self._on_mode, lock=lock)
        bus.subscribe_estop(self._on_estop, lock=lock)

    def _publish(self, replies: list[Reply]) -> None:
        for reply in replies:
            self._thrust.put(reply.thrust)
        for reply in replies:
            self._diag.put(reply.diagnostics)

    def _on_state(self, state: RobotState) -> None:
        with self.ctx.handling():
            self._publish(self.loop.on_state(state, time.monotonic()))

    def _on_crd(self, pred: CrdPrediction) -> None:
        with self.ctx.handling():
            self._publish(self.loop.on_crd(pred))

    def _on_mode(self, msg: ModeCommand) -> None:
        self._publish(self.loop.on_mode(msg.mode))

    def _on_estop(self, msg: EStop) -> None:
        self._publish(self.loop.on_estop(msg.engaged))

    def run(self) -> None:
        """Wait for stop; meanwhile answer lockstep states whose prediction never came."""
        while not self.ctx.stop.wait(_EXPIRE_POLL_S):
            if self.loop.pending:
                with self.ctx.lock:
                    self._publish(self.loop.expire(time.monotonic()))

    def health_extra(self) -> dict[str, float]:
        """solve_us p50/p99, crd age, solve/failure/fallback counters."""
        with self.ctx.lock:
            return self.loop.health()

    def health_status(self) -> tuple[Literal["ok", "degraded", "fault"], str]:
        """:func:`loop_status` of the core."""
        with self.ctx.lock:
            return loop_status(self.loop)


def loop_status(loop: MpcLoop) -> tuple[Literal["ok", "degraded", "fault"], str]:
    """Health of an MPC core: degraded while the e-stop holds, while the last solve failed, and
    while crd is requested but the last answer ran nominal (``fallback_reason`` says why:
    no prediction, a stale one, a residual over the limit, ...)."""
    last = loop.last_reply
    if loop.estop:
        return "degraded", "e-stop: thrust 0"
    if last is None:
        return "ok", ""
    diag = last.diagnostics
    status = diag.status
    if not (status in ("skipped", "estop") or status.startswith("solved")):
        return "degraded", f"last solve: {status}"
    if loop.mode == "crd" and diag.mode_requested == "crd" and diag.mode_used == "nominal":
        return "degraded", f"crd requested, running nominal: {diag.fallback_reason or 'fallback'}"
    return "ok", ""
