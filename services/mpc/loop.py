"""The MPC service's logic without the bus: which state to answer, with which residual, how.

``MpcLoop`` turns messages into replies (ThrustCommand + MpcDiagnostics) and is driven by the
shell (``services.mpc.service``) or by tests:

* A RobotState is due when ``tick % rates.control_per_mpc == 0``. Each due tick is answered
  once; a repeat of the same state (the plant resends while it waits) gets the same reply
  again without a new solve. A tick lower than the last one answered means the plant was reset:
  buffers, warm start and the last command are forgotten.
* Modes (``mpc.mode``, changed by ModeCommand): ``none`` publishes zero thrust (status
  "skipped"); ``nominal`` solves with ω̇_res = 0; ``crd`` solves with the CrdPrediction's
  ``residual_ang_acc_rad_s2``, linearised in thrust with its ``residual_thrust_jacobian``
  (``mpc.crd.linearize_thrust``; J low-passed across solves, ``jacobian_time_constant_s``). In lockstep crd waits for the prediction of the SAME tick (state
  and prediction may arrive in either order; both are buffered by tick) and gives up after
  ``crd.lockstep_wait_s`` of wall time (``expire``), then solves nominal. In realtime it takes
  the latest prediction and falls back to nominal when it is older than ``crd.max_age_ticks``,
  from a later tick (a reset), absent, or its residual exceeds ``crd.residual_limit_rad_s2``.
  Every fallback is named in ``MpcDiagnostics.fallback_reason``.
* ``mpc.excitation`` (data collection) adds random thrust to every solved command
  (``services.mpc.excitation``); the diagnostics' ``thrust_n`` is what was published.
* E-stop (CONTROL_ESTOP engaged, or ``RobotState.estop``): zero thrust, status "estop".
* A failed solve or a NaN publishes zero thrust and says so in ``status``; never raises.

The wall clock enters only through ``expire(now_s)`` (giving up on a missing prediction);
control math uses message content only.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, replace

import numpy as np
import numpy.typing as npt

from services.mpc.consistency import ConsistencyGate
from services.mpc.controller import MpcOutput, RobotThrustModel, ThrustMpc
from services.mpc.excitation import ThrustExcitation
from shared.config.stack import StackConfig
from shared.layout import N_PROPS
from shared.messages import ControllerMode, CrdPrediction, MpcDiagnostics, RobotState, ThrustCommand
from shared.rotations import quat_to_matrix

FloatArray = npt.NDArray[np.float64]
_ZERO3 = (0.0, 0.0, 0.0)
_ZERO4 = (0.0, 0.0, 0.0, 0.0)
_NO_PRED: list[list[float]] = [[], [], []]  # roll, pitch, yaw: no prediction
_CRD_KEEP = 64  # predictions buffered by tick in lockstep
_AXES = ("roll", "pitch", "yaw")  # J's rows (BODY x, y, z), as mpc.crd.jacobian_axes names them


@dataclass(frozen=True, slots=True)
class Reply:
    """What to publish for one tick."""

    thrust: ThrustCommand
    diagnostics: MpcDiagnostics


class MpcLoop:
    """Message-level behaviour of the mpc service (see the module docstring)."""

    def __init__(
        self,
        cfg: StackConfig,
        thrust_models: dict[ControllerMode, RobotThrustModel],
        mpcs: dict[ControllerMode, ThrustMpc],
    ) -> None:
        """The thrust model and the MPC per mode used ("nominal", "crd") built for ``cfg`` (the
        two modes' MPCs are one object unless their weights differ, ``MpcConfig.for_mode``)."""
        self.cfg = cfg
        self.every = cfg.rates.control_per_mpc
        self.lockstep = cfg.lockstep.enabled
        self.thrust_models = thrust_models
        self.mpcs = mpcs
        mpc = mpcs["nominal"]
        self.excitation = ThrustExcitation(cfg.mpc.excitation, cfg.rates.control_dt_s, mpc.f_max_n)
        self.mode: ControllerMode = cfg.mpc.mode
        self.estop = False
        self.last_tick = -1
        self.last_reply: Reply | None = None
        self.pending: dict[int, tuple[RobotState, float]] = {}  # tick -> (state, arrival wall s)
        self.crd: dict[int, CrdPrediction] = {}
        self.latest_crd: CrdPrediction | None = None
        self.solve_us: deque[float] = deque(maxlen=1000)
        self.counts = {"solves": 0, "failures": 0, "fallbacks": 0, "repeats": 0, "resets": 0}
        self.last_residual_age = -1
        self.last_jacobian: FloatArray | None = None  # the J last used (smoothed), crd mode
        axes = cfg.mpc.crd.jacobian_axes
        self._dropped_jacobian_rows = np.array([a not in axes for a in _AXES])  # J rows to zero
        tau = cfg.mpc.crd.consistency_time_constant_s
        self.gate = None if tau is None else ConsistencyGate(tau, cfg.mpc.dt_s, self.every)

    @property
    def mpc(self) -> ThrustMpc:
        """The MPC of the current mode (nominal's in none: its state is reset on every switch)."""
        return self.mpcs["crd" if self.mode == "crd" else "nominal"]

    def _reset_mpcs(self) -> None:
        for mpc in set(self.mpcs.values()):  # one object when both modes share it
            mpc.reset()

    # ---------------------------------------------------------------- inputs

    def on_state(self, state: RobotState, now_s: float) -> list[Reply]:
        """A RobotState arrived (``now_s``: wall time, only to time out a missing prediction)."""
        if state.tick % self.every:
            return []
        if state.tick < self.last_tick:
            self._reset()
        if state.tick == self.last_tick and self.last_reply is not None:
            self.counts["repeats"] += 1
            return [self.last_reply]
        if state.tick in self.pending or state.tick < self.last_tick:
            return []
        if self.mode == "crd" and self.lockstep and not self._blocked(state):
            crd = self.crd.pop(state.tick, None)
            if crd is None:
                self.pending[state.tick] = (state, now_s)
                return []
            return [self._answer(state, crd, "")]
        return [self._answer(state, None, "")]

    def on_crd(self, pred: CrdPrediction) -> list[Reply]:
        """A CrdPrediction arrived: keep it; answer a state that was waiting for it."""
        self.latest_crd = pred
        if not self.lockstep:
            return []
        waiting = self.pending.pop(pred.tick, None)
        if waiting is not None:
            return [self._answer(waiting[0], pred, "")]
        if pred.tick > self.last_tick:
            self.crd[pred.tick] = pred
            for tick in sorted(self.crd)[:-_CRD_KEEP]:
                del self.crd[tick]
        return []

    def on_mode(self, mode: ControllerMode) -> list[Reply]:
        """Switch mode; states waiting for a prediction are answered in the new mode."""
        if mode != self.mode:
            self.mode = mode
            self.mpc.reset()
            if self.gate is not None:
                self.gate.reset()
        if mode == "crd":
            return []
        return self._flush("")

    def on_estop(self, engaged: bool) -> list[Reply]:
        """Engage or release the e-stop; waiting states are answered with zero thrust."""
        self.estop = engaged
        if engaged:
            self._reset_mpcs()
            return self._flush("")
        return []

    def expire(self, now_s: float) -> list[Reply]:
        """Answer (nominal) the states whose prediction has not come within the wait limit."""
        limit = self.cfg.mpc.crd.lockstep_wait_s
        late = [t for t, (_, t_in) in self.pending.items() if now_s - t_in > limit]
        out: list[Reply] = []
        for tick in sorted(late):
            state, _ = self.pending.pop(tick)
            out.append(self._answer(state, None, f"no crd prediction for tick {tick} in {limit} s"))
        return out

    # ---------------------------------------------------------------- answering

    def _blocked(self, state: RobotState) -> bool:
        return self.estop or state.estop

    def _flush(self, reason: str) -> list[Reply]:
        out = [
            self._answer(s, self.crd.pop(t, None), reason)
            for t, (s, _) in sorted(self.pending.items())
        ]
        self.pending.clear()
        return out

    def _reset(self) -> None:
        self.counts["resets"] += 1
        self.pending.clear()
        self.crd.clear()
        self.latest_crd = None
        self.last_reply = None
        self.last_tick = -1
        self.last_jacobian = None
        if self.gate is not None:
            self.gate.reset()
        self._reset_mpcs()

    def _residual(
        self, state: RobotState, crd: CrdPrediction | None, reason: str
    ) -> tuple[CrdPrediction | None, int, str]:
        """(the prediction to use or None for nominal, its age in ticks, fallback reason)."""
        if self.mode != "crd":
            return None, -1, ""
        if reason:
            return None, -1, reason
        if not self.lockstep:
            crd = self.latest_crd
        if crd is None:
            return None, -1, "no crd prediction yet"
        age = state.tick - crd.tick
        if age < 0:
            return None, -1, f"crd prediction from tick {crd.tick} > state tick {state.tick}"
        if age > self.cfg.mpc.crd.max_age_ticks:
            return None, age, f"crd prediction {age} ticks old > {self.cfg.mpc.crd.max_age_ticks}"
        res = np.asarray(crd.residual_ang_acc_rad_s2, dtype=np.float64)
        limit = self.cfg.mpc.crd.residual_limit_rad_s2
        if float(np.abs(res).max()) > limit:
            return None, age, f"crd residual {np.abs(res).max():.3g} rad/s² > {limit}"
        if self.cfg.mpc.crd.trust(crd.feature_z_max) == 0.0:
            return None, age, f"crd features {crd.feature_z_max:.3g} sd outside the training data"
        return crd, age, ""

    def acc_per_thrust(
        self, state: RobotState, used: ControllerMode, crd: CrdPrediction | None = None
    ) -> FloatArray:
        """M of mode ``used`` at ``state``, standing on the feet ``mpc.model.contacts`` names
        (all of them, unless the sim's ground truth is asked for), or in crd mode with
        ``mpc.crd.contacts: predicted`` on the feet ``crd`` predicts down."""
        q = np.asarray(state.joint_pos_rad, dtype=np.float64)
        feet: tuple[bool, ...] | None = None
        if used == "crd" and crd is not None and self.cfg.mpc.crd.contacts == "predicted":
            feet = tuple(p >= 0.5 for p in crd.contact_prob)
        elif self.cfg.mpc.model.contacts == "ground_truth":
            feet = state.foot_contact
        return self.thrust_models[used].acc_per_thrust(q, feet)

    def _lateral(self, state: RobotState, used: ControllerMode) -> tuple[FloatArray | None, float]:
        """(L, body-y base velocity [m/s]) for the lateral velocity state; (None, 0) when off."""
        if not self.mpc.model.lateral:
            return None, 0.0
        q = np.asarray(state.joint_pos_rad, dtype=np.float64)
        rot = quat_to_matrix(state.base_quat_xyzw)
        v_body = rot.T @ np.asarray(state.base_lin_vel_m_s, dtype=np.float64)
        return self.thrust_models[used].lateral_acc_per_thrust(q), float(v_body[1])

    def _model_terms(
        self, state: RobotState, used: ControllerMode, crd: CrdPrediction | None
    ) -> tuple[FloatArray, FloatArray]:
        """(M, affine ω̇ term) for the solve: nominal, or CRD's residual (linearised in thrust).

        With ``mpc.crd.linearize_thrust`` the learned ω̇_res(f) is replaced by its tangent at
        the applied thrust f_a: ω̇ ≈ M f + ω̇_res(f_a) + J (f - f_a) = (M + J) f + (ω̇_res - J f_a).
        """
        m = self.acc_per_thrust(state, used, crd)
        if crd is None:
            return m, np.zeros(3)
        raw = np.asarray(crd.residual_ang_acc_rad_s2, dtype=np.float64)
        applied = np.asarray(state.thrust_n, dtype=np.float64)
        trust = self.cfg.mpc.crd.trust(crd.feature_z_max)  # 1 inside the trust region
        if self.gate is not None:
            omega = np.asarray(state.base_ang_vel_rad_s, dtype=np.float64)
            self.gate.observe(state.tick, omega, applied, m, raw)
            trust *= self.gate.weight()
        res = trust * raw
        if not self.cfg.mpc.crd.linearize_thrust:
            return m, res
        jac = trust * np.asarray(crd.residual_thrust_jacobian, dtype=np.float64).reshape(3, N_PROPS)
        jac[self._dropped_jacobian_rows] = 0.0
        tau = self.cfg.mpc.crd.jacobian_time_constant_s
        if tau is not None and self.last_jacobian is not None:
            a = math.exp(-self.cfg.mpc.dt_s / tau)
            jac = a * self.last_jacobian + (1.0 - a) * jac
        self.last_jacobian = jac
        floor = self.cfg.mpc.crd.roll_authority_floor
        if floor is not None:
            jac = floor_roll_authority(m, jac, floor)
        return m + jac, res - jac @ applied

    def _answer(self, state: RobotState, crd: CrdPrediction | None, reason: str) -> Reply:
        """Solve (or not) for ``state``; remember the reply as the answer to its tick."""
        self.last_tick = max(self.last_tick, state.tick)
        for tick in [t for t in self.crd if t <= state.tick]:
            del self.crd[tick]
        if self._blocked(state) or self.mode == "none":
            status = "estop" if self._blocked(state) else "skipped"
            if self._blocked(state):
                self._reset_mpcs()
            reply = self._reply(state, status=status, out=None, residual=None, age=-1, fallback="")
        else:
            pred, age, fallback = self._residual(state, crd, reason)
            self.last_residual_age = age
            if fallback:
                self.counts["fallbacks"] += 1
            used: ControllerMode = "crd" if pred is not None else "nominal"
            m, affine = self._model_terms(state, used, pred)
            lateral, v_y = self._lateral(state, used)
            out = self.mpc.solve(
                np.asarray(state.base_rpy_rad, dtype=np.float64),
                np.asarray(state.base_ang_vel_rad_s, dtype=np.float64),
                np.asarray(state.thrust_n, dtype=np.float64),
                m,
                affine,
                lateral_acc_per_thrust=lateral,
                lateral_vel_m_s=v_y,
            )
            if out.ok and self.excitation.enabled:
                excited = self.excitation.apply(state.tick, out.thrust_n)
                out = replace(out, thrust_n=excited, speed_rad_s=np.sqrt(excited / self.mpc.c_f))
            residual = (
                np.asarray(pred.residual_ang_acc_rad_s2, dtype=np.float64)
                if pred is not None
                else None
            )
            self.counts["solves"] += 1
            self.solve_us.append(out.solve_us)
            if not out.ok:
                self.counts["failures"] += 1
            reply = self._reply(
                state,
                status=out.status,
                out=out,
                residual=residual,
                age=age,  # of the prediction considered, also when it was too old
                fallback=fallback,
                used=used,
            )
        self.last_reply = reply
        return reply

    def _reply(
        self,
        state: RobotState,
        *,
        status: str,
        out: MpcOutput | None,
        residual: FloatArray | None,
        age: int,
        fallback: str,
        used: ControllerMode = "none",
    ) -> Reply:
        thrust = tuple(out.thrust_n.tolist()) if out is not None else _ZERO4
        speed = tuple(out.speed_rad_s.tolist()) if out is not None else _ZERO4
        command = ThrustCommand(tick=state.tick, thrust_n=thrust, prop_speed_rad_s=speed)
        pred = self.mpc.predicted_attitude().T.tolist() if out is not None and out.ok else _NO_PRED
        diag = MpcDiagnostics(
            tick=state.tick,
            mode_requested=self.mode,
            mode_used=used if out is not None else "none",
            fallback_reason=fallback,
            status=status,
            iterations=out.iterations if out is not None else 0,
            solve_us=out.solve_us if out is not None else 0.0,
            horizon_dt_s=self.cfg.mpc.dt_s,
            pred_roll_rad=tuple(pred[0]),
            pred_pitch_rad=tuple(pred[1]),
            pred_yaw_rad=tuple(pred[2]),
            residual_ang_acc_rad_s2=_vec3(residual) if residual is not None else _ZERO3,
            residual_age_ticks=age,
            thrust_n=thrust if len(thrust) == N_PROPS else _ZERO4,
        )
        return Reply(thrust=command, diagnostics=diag)

    # ---------------------------------------------------------------- health

    def health(self) -> dict[str, float]:
        """Gauges for Health.extra: solve time p50/p99 [µs], crd age [ticks], counters."""
        arr = np.asarray(self.solve_us, dtype=np.float64)
        p50, p99 = np.percentile(arr, [50, 99]).tolist() if arr.size else [0.0, 0.0]
        out = {"solve_us_p50": round(p50, 1), "solve_us_p99": round(p99, 1)}
        out["crd_age_ticks"] = float(self.last_residual_age)
        out.update({k: float(v) for k, v in self.counts.items()})
        return out


def _vec3(a: FloatArray) -> tuple[float, float, float]:
    return (float(a[0]), float(a[1]), float(a[2]))


def floor_roll_authority(m: FloatArray, jac: FloatArray, floor: float) -> FloatArray:
    """J with its roll row raised where it would leave prop i less than ``floor`` of its
    nominal roll authority: sign(M_0i) (M + J)_0i >= floor |M_0i| (``mpc.crd.roll_authority_floor``).

    Only lowers the learned correction's magnitude; entries already above the floor, and
    pitch and yaw, are unchanged.
    """
    nominal = m[0]
    sign = np.sign(nominal)
    shortfall = floor * np.abs(nominal) - sign * (nominal + jac[0])
    if not (shortfall > 0.0).any():
        return jac
    out = jac.copy()
    out[0] += sign * np.maximum(shortfall, 0.0)
    return out
