"""The dashboard's health panel: every service alive or not, its rate and drops, plus the
controller's own vital signs (MPC mode, status and solve time, CRD age) from the newest
diagnostics. Rendered as one markdown table, refreshed about twice a second.
"""

from __future__ import annotations

import time
from typing import Any

from web.signals import ServiceHealth, Signals

_STALE_S = 2.0  # Health older than this (4 periods) is shown as stale


def _gauges(extra: dict[str, float]) -> str:
    return ", ".join(f"{k} {v:.4g}" for k, v in sorted(extra.items())[:4])


def service_rows(services: dict[str, tuple[bool, ServiceHealth | None]], now: float) -> list[str]:
    """One markdown row per service."""
    rows = []
    for name, (alive, sh) in services.items():
        mark = "up" if alive else "**DOWN**"
        if sh is None:
            rows.append(f"| {name} | {mark} | - | - | - | - |")
            continue
        h = sh.health
        stale = " (stale)" if now - sh.received > _STALE_S else ""
        drops = sum(h.drops.values())
        status = h.status if h.status == "ok" else f"**{h.status}** {h.detail[:40]}"
        rows.append(
            f"| {name} | {mark} | {status}{stale} | {h.loop_hz:.0f} | {drops} | {_gauges(h.extra)} |"
        )
    return rows


def control_summary(signals: Signals) -> str:
    """MPC mode, status and solve time; CRD age and model; applied e-stop and push."""
    lines = []
    mpc = signals.mpc.get()
    if mpc is not None:
        fallback = f" ({mpc.fallback_reason})" if mpc.fallback_reason else ""
        lines.append(
            f"**MPC** mode {mpc.mode_used} (requested {mpc.mode_requested}){fallback}, "
            f"{mpc.status}, solve {mpc.solve_us:.0f} µs, {mpc.iterations} it"
        )
    crd = signals.crd.get()
    age = signals.crd_age_ticks()
    if crd is not None:
        lines.append(f"**CRD** {crd.model_id}, age {age} ticks, inference {crd.infer_us:.0f} µs")
    s = signals.state.get()
    if s is not None:
        fx, fy, fz = s.push_force_world_n
        push = f", push ({fx:g}, {fy:g}, {fz:g}) N" if any(s.push_force_world_n) else ""
        estop = ", **E-STOP**" if s.estop else ""
        lines.append(f"**plant** tick {s.tick}, t = {s.t_s:.2f} s{push}{estop}")
    return "  \n".join(lines) if lines else "waiting for data ..."


class HealthPanel:
    """A folder with the service table and the control summary."""

    def __init__(self, gui: Any, signals: Signals) -> None:
        self._signals = signals
        with gui.add_folder("Health"):
            self._summary = gui.add_markdown("waiting for data ...")
            self._table = gui.add_markdown("")
        self._last = ("", "")

    def update(self) -> None:
        """Refresh the panel (render thread); sends nothing when nothing changed."""
        rows = service_rows(self._signals.services(), time.monotonic())
        table = (
            "| service | alive | status | Hz | drops | gauges |\n|---|---|---|---|---|---|\n"
            + "\n".join(rows)
        )
        summary = control_summary(self._signals)
        if (summary, table) == self._last:
            return
        if summary != self._last[0]:
            self._summary.content = summary
        if table != self._last[1]:
            self._table.content = table
        self._last = (summary, table)
