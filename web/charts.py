"""The dashboard's live charts (uPlot through viser), redrawn from the ring buffers.

One table (``CHARTS``) says what each chart shows: its time base (the ring whose samples set
the x axis) and its series, each a column of one of the rings. A series from another ring is
interpolated onto the time base (e.g. the MPC's predicted roll onto the state's samples).
Redraws are capped at ``max_points`` per series, so the cost does not grow with the window.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from shared.config.dashboard import DashboardConfig
from shared.layout import LEGS
from web.ring import FloatArray, Ring
from web.signals import CRD_COLS, MPC_COLS, STATE_COLS, Signals

Source = Literal["state", "mpc", "crd"]
_COLUMNS: dict[Source, tuple[str, ...]] = {"state": STATE_COLS, "mpc": MPC_COLS, "crd": CRD_COLS}
_LEG_COLORS = ("#e6194b", "#3cb44b", "#4363d8", "#f58231")
_XYZ_COLORS = ("#d62728", "#2ca02c", "#1f77b4")


@dataclass(frozen=True)
class SeriesSpec:
    """One line: a column of a ring, its legend label and style."""

    label: str
    source: Source
    column: str
    color: str
    dash: bool = False


@dataclass(frozen=True)
class ChartSpec:
    """One chart: a title, the ring that sets its x axis, its lines, an optional fixed y range."""

    title: str
    base: Source
    series: tuple[SeriesSpec, ...]
    y_range: tuple[float, float] | None = None


CHARTS: tuple[ChartSpec, ...] = (
    ChartSpec(
        "attitude (deg) and MPC predicted roll",
        "state",
        (
            SeriesSpec("roll", "state", "roll", _XYZ_COLORS[0]),
            SeriesSpec("pitch", "state", "pitch", _XYZ_COLORS[1]),
            SeriesSpec("yaw", "state", "yaw", _XYZ_COLORS[2]),
            SeriesSpec("MPC roll x1", "mpc", "pred_roll", "#111111", dash=True),
        ),
    ),
    ChartSpec(
        "thrust per propeller (N)",
        "state",
        tuple(
            SeriesSpec(leg, "state", f"thrust_{i}", _LEG_COLORS[i]) for i, leg in enumerate(LEGS)
        ),
    ),
    ChartSpec(
        "contact: CRD probability (solid) vs ground truth (dashed)",
        "state",
        tuple(
            s
            for i, leg in enumerate(LEGS)
            for s in (
                SeriesSpec(f"{leg} p", "crd", f"contact_prob_{i}", _LEG_COLORS[i]),
                SeriesSpec(f"{leg} gt", "state", f"contact_gt_{i}", _LEG_COLORS[i], dash=True),
            )
        ),
        y_range=(-0.05, 1.05),
    ),
    ChartSpec(
        "CRD residual angular acceleration (rad/s², body)",
        "crd",
        tuple(SeriesSpec(a, "crd", f"res_{a}", _XYZ_COLORS[k]) for k, a in enumerate("xyz")),
    ),
    ChartSpec(
        "base velocity (m/s, world)",
        "state",
        (
            SeriesSpec("vx", "state", "vx", _XYZ_COLORS[0]),
            SeriesSpec("vy", "state", "vy", _XYZ_COLORS[1]),
        ),
    ),
)


def chart_data(
    spec: ChartSpec, rows: dict[Source, FloatArray], window_s: float, max_points: int
) -> tuple[FloatArray, ...]:
    """(t, y_1, ..., y_n) for ``spec`` from ring snapshots; other rings interpolated onto t."""
    base = rows[spec.base]
    keep = base[:, 0] >= base[-1, 0] - window_s if len(base) else np.zeros(0, dtype=bool)
    base = base[keep]
    if max_points > 0 and len(base) > max_points:
        stride = -(-len(base) // max_points)
        base = base[(len(base) - 1) % stride :: stride]
    t = base[:, 0]
    out: list[FloatArray] = [t]
    for s in spec.series:
        col = _COLUMNS[s.source].index(s.column)
        if s.source == spec.base:
            out.append(base[:, col])
            continue
        other = rows[s.source]
        if len(other) < 2 or len(t) == 0:
            out.append(np.full(len(t), np.nan))
        else:
            out.append(np.interp(t, other[:, 0], other[:, col], left=np.nan, right=np.nan))
    return tuple(out)


class Charts:
    """The chart folder: a time-window slider, a refresh-rate slider, and one uPlot per spec."""

    def __init__(
        self, gui: Any, signals: Signals, cfg: DashboardConfig, max_points: int = 400
    ) -> None:
        self._signals = signals
        self._max_points = max_points
        with gui.add_folder("Charts"):
            self._window = gui.add_slider(
                "window (s)", min=1.0, max=cfg.history_s, step=1.0, initial_value=cfg.window_s
            )
            self._refresh = gui.add_slider(
                "refresh (Hz)",
                min=0.5,
                max=cfg.render_hz,
                step=0.5,
                initial_value=min(cfg.chart_hz, cfg.render_hz),
            )
            self._plots = [self._add(gui, spec) for spec in CHARTS]

    @staticmethod
    def _add(gui: Any, spec: ChartSpec) -> Any:
        series: list[dict[str, Any]] = [{"label": "t (s)"}]
        for s in spec.series:
            series.append(
                {
                    "label": s.label,
                    "stroke": s.color,
                    "width": 1.5,
                    **({"dash": [6, 4]} if s.dash else {}),
                }
            )
        y: dict[str, Any] = {"auto": True}
        if spec.y_range is not None:
            y = {"auto": False, "range": list(spec.y_range)}
        # two placeholder points: a chart created from empty data keeps a NaN x scale forever
        placeholder = (np.array([0.0, 1.0]), *(np.zeros(2) for _ in spec.series))
        return gui.add_uplot(
            data=placeholder,
            series=tuple(series),
            title=spec.title,
            scales={"x": {"time": False, "auto": True}, "y": y},
            legend={"show": True},
            aspect=1.8,
        )

    @property
    def refresh_hz(self) -> float:
        """The refresh rate chosen in the page."""
        return float(self._refresh.value)

    @property
    def window_s(self) -> float:
        """The time window chosen in the page."""
        return float(self._window.value)

    def update(self) -> None:
        """Redraw every chart from the newest ring contents (render thread)."""
        window = self.window_s
        rings: dict[Source, Ring] = {
            "state": self._signals.state_ring,
            "mpc": self._signals.mpc_ring,
            "crd": self._signals.crd_ring,
        }
        rows = {name: ring.last(window + 1.0) for name, ring in rings.items()}
        for spec, plot in zip(CHARTS, self._plots, strict=True):
            if len(rows[spec.base]) < 2:
                continue
            data = chart_data(spec, rows, window, self._max_points)
            plot.data = tuple(a.astype(np.float32) for a in data)
