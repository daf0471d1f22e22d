"""The dashboard's pure parts: ring buffers, chart data, signals, push maths, panels, quaternions."""

from __future__ import annotations

import math
import socket
from collections.abc import Callable
from typing import Any

import msgspec
import numpy as np
import pytest

from shared.bus import Channel, DropCounter, Latest
from shared.config import StackConfig
from shared.messages import CrdPrediction, Health, MpcDiagnostics, Msg, Push, PushAck
from tests.samples import samples
from thrustwalk.benchmarks.sample import sample_state
from web.charts import CHARTS, chart_data
from web.controls import describe_ack, push_force
from web.health_panel import control_summary, deadline_lines, service_rows
from web.ring import Ring
from web.robot_view import axis_angle, matrix_to_quat, quat_mul
from web.scene import prob_color
from web.service import PortBusyError, redraw_due, start_server
from web.signals import CRD_COLS, MPC_COLS, STATE_COLS, ServiceHealth, Signals


class FakeSample:
    def __init__(self, payload: bytes) -> None:
        self.payload = self
        self._bytes = payload

    def to_bytes(self) -> bytes:
        return self._bytes


class FakeRing:
    """What Zenoh's RingChannel hands the drain: samples, then None."""

    def __init__(self) -> None:
        self.waiting: list[FakeSample] = []

    def try_recv(self) -> FakeSample | None:
        return self.waiting.pop(0) if self.waiting else None


class FakeBus:
    """Records subscriptions instead of opening Zenoh; channels are rings the test fills."""

    robot = "husky"

    def __init__(self) -> None:
        self.subscribed: list[str] = []
        self.rings: dict[str, FakeRing] = {}
        self.drops = DropCounter()

    def subscribe(self, topic: Any, callback: Callable[[Msg], None], **_: str) -> None:
        self.subscribed.append(topic.name)

    def channel(self, topic: Any, capacity: int, **_: str) -> Channel[Any]:
        self.subscribed.append(topic.name)
        ring = self.rings[topic.name] = FakeRing()
        return Channel(ring, topic.msg_type, topic.name, self.drops)

    def latest(self, topic: Any, **_: str) -> Latest[Msg]:
        self.subscribed.append(topic.name)
        return Latest()

    def watch_alive(self, callback: Callable[[str, bool], None]) -> None:
        self.subscribed.append("alive")


def _signals(bus: FakeBus | None = None) -> Signals:
    return Signals(bus or FakeBus(), StackConfig())  # type: ignore[arg-type]


def test_ring_keeps_the_newest_rows_in_order_and_windows_them() -> None:
    ring = Ring(5, 2)
    for k in range(8):
        ring.append([k * 0.5, k])
    rows = ring.last(10.0)
    assert rows[:, 1].tolist() == [3, 4, 5, 6, 7]
    assert ring.last(1.0)[:, 1].tolist() == [5, 6, 7]
    assert ring.last(10.0, max_points=2)[:, 1].tolist() == [4, 7]  # stride 3, newest kept


def test_ring_clears_when_time_goes_backwards() -> None:
    ring = Ring(10, 1)
    for t in (0.0, 1.0, 2.0, 0.5):
        ring.append([t])
    assert ring.last(100.0)[:, 0].tolist() == [0.5]
    assert len(Ring(3, 1).last(1.0)) == 0


def test_chart_data_interpolates_other_sources_onto_the_time_base() -> None:
    state = np.zeros((11, len(STATE_COLS)))
    state[:, 0] = np.arange(11) * 0.1
    state[:, STATE_COLS.index("roll")] = np.arange(11)
    mpc = np.zeros((3, len(MPC_COLS)))
    mpc[:, 0] = (0.0, 0.5, 1.0)
    mpc[:, 1] = (0.0, 5.0, 10.0)
    crd = np.zeros((0, len(CRD_COLS)))
    attitude = CHARTS[0]
    t, roll, _pitch, _yaw, pred = chart_data(
        attitude, {"state": state, "mpc": mpc, "crd": crd}, window_s=0.5, max_points=0
    )
    np.testing.assert_allclose(t, [0.5, 0.6, 0.7, 0.8, 0.9, 1.0])
    np.testing.assert_allclose(roll, [5, 6, 7, 8, 9, 10])
    np.testing.assert_allclose(pred, [5, 6, 7, 8, 9, 10])
    contact = CHARTS[2]
    data = chart_data(contact, {"state": state, "mpc": mpc, "crd": crd}, 10.0, 0)
    assert np.isnan(data[1]).all()  # no CRD yet: gaps, not zeros pretending to be data


def test_every_chart_series_names_a_real_column() -> None:
    cols = {"state": STATE_COLS, "mpc": MPC_COLS, "crd": CRD_COLS}
    for chart in CHARTS:
        for s in chart.series:
            assert s.column in cols[s.source], (chart.title, s.column)


def test_signals_decimate_state_and_time_mpc_and_crd_by_tick() -> None:
    sig = _signals()
    cfg = StackConfig()
    for tick in range(20):
        sig.on_state(sample_state(tick))
    state = sig.state.get()
    assert state is not None and state.tick == 19
    assert len(sig.state_ring) == 20 // cfg.dashboard.chart_decimation
    mpc = samples()[MpcDiagnostics]
    assert isinstance(mpc, MpcDiagnostics)
    sig.on_mpc(mpc)
    row = sig.mpc_ring.last(1e9)[-1]
    assert row[0] == pytest.approx(mpc.tick * cfg.rates.control_dt_s + mpc.horizon_dt_s)
    assert row[1] == pytest.approx(math.degrees(mpc.pred_roll_rad[0]))
    crd = samples()[CrdPrediction]
    assert isinstance(crd, CrdPrediction)
    sig.on_crd(crd)
    assert sig.crd_age_ticks() == 19 - crd.tick


def test_drain_charts_every_state_and_decodes_the_newest_whole() -> None:
    bus = FakeBus()
    sig = _signals(bus)
    assert set(bus.subscribed) >= {"state/mpc_rate", "mpc/diagnostics", "crd/prediction"}
    ring = bus.rings["state/mpc_rate"]
    for tick in (0, 5, 10):
        ring.waiting.append(FakeSample(msgspec.json.encode(sample_state(tick))))
    ring.waiting.append(FakeSample(b'{"tick": 15, "t_s": null}'))  # bad: no row, counted
    bus.rings["mpc/diagnostics"].waiting.append(
        FakeSample(msgspec.json.encode(samples()[MpcDiagnostics]))
    )
    assert sig.state.get() is None  # nothing is decoded before the drain
    assert sig.drain() == 5
    assert len(sig.state_ring) == 3
    assert sig.state_ring.last(1e9)[:, 0].tolist() == [sample_state(t).t_s for t in (0, 5, 10)]
    state = sig.state.get()
    assert state == sample_state(10)  # the newest valid one
    assert bus.drops.snapshot() == {"state/mpc_rate:nonfinite": 1}
    ring.waiting.append(FakeSample(msgspec.json.encode(sample_state(20))))
    sig.drain()
    state = sig.state.get()
    assert state == sample_state(20) and sig.mpc.get() == samples()[MpcDiagnostics]
    assert sig.drain() == 0


def test_push_force_directions() -> None:
    assert push_force(15.0, "+y", 0.0) == (0.0, 15.0, 0.0)
    assert push_force(15.0, "-x", 0.0) == (-15.0, 0.0, 0.0)
    fx, fy, fz = push_force(10.0, "angle", 90.0)
    assert (fx, fy, fz) == pytest.approx((0.0, 10.0, 0.0))
    push = Push(force_world_n=(0.0, 15.0, 0.0), duration_s=0.5)
    ok = describe_ack(PushAck(push_id="a", accepted=True, start_s=2.0), push)
    assert "accepted" in ok and "(0, 15, 0) N" in ok
    no = describe_ack(PushAck(push_id="a", accepted=False, reason="too strong"), push)
    assert "refused" in no and "too strong" in no


def test_health_rows_and_summary() -> None:
    h = samples()[Health]
    assert isinstance(h, Health)
    rows = service_rows({"sim": (True, ServiceHealth(h, 0.0)), "mpc": (False, None)}, 1.0)
    assert rows[0].startswith("| sim | up | ok") and "| 2 |" in rows[0]
    assert rows[1].startswith("| mpc | **DOWN**")
    stale = service_rows({"sim": (True, ServiceHealth(h, 0.0))}, 100.0)
    assert "stale" in stale[0]
    sig = _signals()
    assert "waiting" in control_summary(sig)
    sig.on_state(msgspec.structs.replace(sample_state(3), push_force_world_n=(0.0, 15.0, 0.0)))
    mpc = samples()[MpcDiagnostics]
    assert isinstance(mpc, MpcDiagnostics)
    sig.on_mpc(mpc)
    text = control_summary(sig)
    assert "push (0, 15, 0) N" in text and "mode nominal (requested crd)" in text


def test_the_plants_deadline_accounting_is_shown() -> None:
    h = samples()[Health]
    assert isinstance(h, Health)
    assert deadline_lines({"sim": (True, ServiceHealth(h, 0.0))}) == []  # no counters: no line
    extra = {
        "overruns": 3.0,
        "skipped_ticks": 148.0,
        "deadline_miss_rate": 0.151,
        "joint_cmd_age_max_ticks": 2.0,
        "thrust_cmd_age_max_ticks": 7.0,
    }
    degraded = msgspec.structs.replace(
        h, status="degraded", detail="deadline misses: " + "x" * 80, extra=extra
    )
    (line,) = deadline_lines({"sim": (True, ServiceHealth(degraded, 0.0))})
    assert "15.1 % missed" in line and "3 late, 148 skipped" in line
    assert "joints 2, thrust 7 ticks" in line
    (row,) = service_rows({"sim": (True, ServiceHealth(degraded, 0.0))}, 0.0)
    assert "**degraded** deadline misses: " + "x" * 80 in row  # the reason is not cut short


def test_quaternions() -> None:
    q = axis_angle((0.0, 0.0, 1.0), math.pi / 2)
    assert q == pytest.approx((math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4)))
    qq = quat_mul(q, q)
    assert qq == pytest.approx((0.0, 0.0, 0.0, 1.0), abs=1e-12)
    rot_z90 = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    assert matrix_to_quat(rot_z90) == pytest.approx(q)
    rot_x180 = np.diag([1.0, -1.0, -1.0])
    assert np.abs(matrix_to_quat(rot_x180)) == pytest.approx((0.0, 1.0, 0.0, 0.0))


def test_prob_color_goes_grey_to_green() -> None:
    assert prob_color(0.0) == (190, 190, 190)
    assert prob_color(1.0) == (30, 190, 70)
    assert prob_color(2.0) == prob_color(1.0)


def test_busy_port_fails_loudly() -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        with pytest.raises(PortBusyError, match=str(port)):
            start_server("127.0.0.1", port)


def test_redraws_are_paced_in_sim_time_too() -> None:
    assert redraw_due(1.0, -math.inf, 0.05)
    assert not redraw_due(1.02, 1.0, 0.05)  # a slow plant: not yet 50 ms of sim time
    assert redraw_due(1.05, 1.0, 0.05)
    assert redraw_due(0.1, 1.0, 0.05)  # reset or replay restart
