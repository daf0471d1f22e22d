"""What the dashboard (and the rerun bridge) show, gathered from the bus in one place.

The subscriptions are :class:`shared.bus.Channel` rings inside Zenoh: no Python runs on Zenoh's
threads for them, so the page never slows a publisher. The renderer calls :meth:`Signals.drain`
at its own pace (every frame with a page open, ``IDLE_DRAIN_S`` without), which keeps the newest
message of each topic (decoded whole only then, for the newest), a row per sample in the chart
rings (decoded from the few fields the charts use), and the newest Health per service. A ring
that overflows between two drains loses its oldest samples (a gap in a chart, never a stall).

The state comes from ``STATE_MPC`` (the plant's MPC ticks, 100 Hz by default): the charts keep
every ``chart_decimation``-th tick of it and the scene draws at 20 Hz, so 500 Hz would be waste.

Chart time is sim time: ``RobotState.t_s``, and ``tick * control_dt_s`` for messages that carry
only the tick they answer, so live runs and replays line up the same way.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass

import msgspec

from shared.bus import Bus, Latest
from shared.config import StackConfig
from shared.layout import N_LEGS
from shared.messages import (
    CrdPrediction,
    Health,
    Legs4b,
    MpcDiagnostics,
    Props4,
    RobotState,
    Tick,
    Vec3,
)
from shared.topics import CRD_PREDICTION, HEALTH, MPC_DIAGNOSTICS, STATE_MPC
from web.ring import Ring

DEG = 180.0 / math.pi
IDLE_DRAIN_S = 0.5  # how often the renderer drains the channels with no page open
_BACKLOG_S = 5.0  # each channel holds this long of its topic's rate between two drains

# Columns of the chart rings (column 0 is the time in seconds).
STATE_COLS = (
    "t",
    *("roll", "pitch", "yaw"),  # deg
    *(f"thrust_{i}" for i in range(N_LEGS)),  # N, applied
    *(f"contact_gt_{i}" for i in range(N_LEGS)),  # 0/1, NaN when unknown (hardware)
    *("vx", "vy"),  # m/s, world
)
MPC_COLS = ("t", "pred_roll", "solve_us")  # pred_roll: deg, x_1 of the horizon, at t + dt
CRD_COLS = ("t", *(f"contact_prob_{i}" for i in range(N_LEGS)), "res_x", "res_y", "res_z")


class StateRow(msgspec.Struct, frozen=True):
    """The part of a RobotState the charts read (msgspec skips the other fields undecoded)."""

    tick: Tick
    t_s: float
    base_rpy_rad: Vec3
    thrust_n: Props4
    base_lin_vel_m_s: Vec3
    foot_contact: Legs4b | None = None


@dataclass(frozen=True)
class ServiceHealth:
    """The newest Health of one service and when it arrived (monotonic seconds)."""

    health: Health
    received: float


class Signals:
    """The dashboard's topics on ``bus``, drained by :meth:`drain`; safe to read from any thread."""

    def __init__(self, bus: Bus, cfg: StackConfig) -> None:
        d = cfg.dashboard
        self._dt = cfg.rates.control_dt_s
        self._decimation = d.chart_decimation
        state_hz = cfg.rates.control_hz / d.chart_decimation
        self.state_ring = Ring(int(d.history_s * state_hz) + 2, len(STATE_COLS))
        self.mpc_ring = Ring(int(d.history_s * cfg.rates.mpc_hz) + 2, len(MPC_COLS))
        self.crd_ring = Ring(int(d.history_s * cfg.rates.mpc_hz) + 2, len(CRD_COLS))
        self.state: Latest[RobotState] = Latest()
        self.mpc: Latest[MpcDiagnostics] = Latest()
        self.crd: Latest[CrdPrediction] = Latest()
        self._lock = threading.Lock()
        self._drain_lock = threading.Lock()
        self._health: dict[str, ServiceHealth] = {}
        self._alive: dict[str, bool] = {}
        backlog = max(16, int(_BACKLOG_S * cfg.rates.mpc_hz))
        self._state_in = bus.channel(STATE_MPC, backlog)
        self._mpc_in = bus.channel(MPC_DIAGNOSTICS, backlog)
        self._crd_in = bus.channel(CRD_PREDICTION, backlog)
        self._health_in = bus.channel(HEALTH, 256, service="*")
        self._row = msgspec.json.Decoder(StateRow).decode
        bus.watch_alive(self.on_alive)

    def drain(self) -> int:
        """Take in everything that arrived since the last drain; returns how many messages."""
        with self._drain_lock:  # the render and health threads may both call it
            payloads = self._state_in.payloads()
            for p in payloads:
                self._state_row(p)
            for p in reversed(payloads):  # the newest valid one, decoded whole
                newest = self._state_in.decode(p)
                if newest is not None:
                    self.state.set(newest)
                    break
            mpcs, crds, healths = (
                self._mpc_in.drain(),
                self._crd_in.drain(),
                self._health_in.drain(),
            )
            for m in mpcs:
                self.on_mpc(m)
            for c in crds:
                self.on_crd(c)
            for h in healths:
                self.on_health(h)
            return len(payloads) + len(mpcs) + len(crds) + len(healths)

    # -- one message each (from drain; also called directly by tests) -------------------------

    def _state_row(self, payload: bytes) -> None:
        try:
            row = self._row(payload)
        except (msgspec.DecodeError, msgspec.ValidationError):
            return  # the whole-message decode of the newest counts bad payloads
        self._chart_state(row)

    def _chart_state(self, s: StateRow | RobotState) -> None:
        if s.tick % self._decimation:
            return
        gt = s.foot_contact
        contact = [float(c) for c in gt] if gt is not None else [math.nan] * N_LEGS
        roll, pitch, yaw = s.base_rpy_rad
        vx, vy, _ = s.base_lin_vel_m_s
        self.state_ring.append(
            [s.t_s, roll * DEG, pitch * DEG, yaw * DEG, *s.thrust_n, *contact, vx, vy]
        )

    def on_state(self, s: RobotState) -> None:
        """Keep the newest state; every ``chart_decimation``-th one goes into the chart ring."""
        self.state.set(s)
        self._chart_state(s)

    def on_mpc(self, m: MpcDiagnostics) -> None:
        """Keep the newest diagnostics and chart the first predicted roll, at its own time."""
        self.mpc.set(m)
        pred = m.pred_roll_rad[0] * DEG if m.pred_roll_rad else math.nan
        self.mpc_ring.append([m.tick * self._dt + m.horizon_dt_s, pred, m.solve_us])

    def on_crd(self, c: CrdPrediction) -> None:
        """Keep the newest prediction and chart contact probabilities and residual."""
        self.crd.set(c)
        self.crd_ring.append([c.tick * self._dt, *c.contact_prob, *c.residual_ang_acc_rad_s2])

    def on_health(self, h: Health) -> None:
        """Keep the newest Health per service."""
        with self._lock:
            self._health[h.service] = ServiceHealth(h, time.monotonic())

    def on_alive(self, service: str, alive: bool) -> None:
        """Track liveliness tokens (the authority on up or down)."""
        with self._lock:
            self._alive[service] = alive

    def on_alive_query(self, present: set[str]) -> None:
        """Merge a liveliness query: a watch can miss a token declared while it subscribed."""
        with self._lock:
            for name in present:
                self._alive[name] = True

    def poll_alive(self, bus: Bus, stop: threading.Event, period_s: float = 2.0) -> None:
        """Query liveliness every ``period_s`` until ``stop`` (run on its own thread)."""
        while not stop.wait(period_s):
            try:
                self.on_alive_query(bus.alive_services(timeout_s=1.0))
            except Exception:  # the session is closing
                return

    # -- reads ----------------------------------------------------------------------------------

    def services(self) -> dict[str, tuple[bool, ServiceHealth | None]]:
        """Every service seen (token or Health): alive?, newest Health."""
        with self._lock:
            names = sorted(set(self._alive) | set(self._health))
            return {n: (self._alive.get(n, False), self._health.get(n)) for n in names}

    def crd_age_ticks(self) -> int | None:
        """How many control ticks the newest CRD prediction lags the newest state."""
        s, c = self.state.get(), self.crd.get()
        return None if s is None or c is None else s.tick - c.tick
