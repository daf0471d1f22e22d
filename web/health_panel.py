"""The dashboard's health panel: every service alive or not, its rate and drops, plus the
controller's own vital signs (MPC mode, status and solve time, CRD age) from the newest
diagnostics, and the plant's deadline accounting (late and skipped ticks, the miss rate that
turns its status ``degraded``, how old the commands it applied were). Rendered as one markdown
table, refreshed about twice a second.
"""

from __future__ import annotations

import time
from typing import Any

from web.signals import ServiceHealth, Signals

_STALE_S = 2.0  # Health older than this (4 periods) is shown as stale
_DETAIL_CHARS = 100  # of a status's reason (a deadline reason is ~90)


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
        status = h.status if h.status == "ok" else f"**{h.status}** {h.detail[:_DETAIL_CHARS]}"
        rows.append(
            f"| {name} | {mark} | {status}{stale} | {h.loop_hz:.0f} | {drops} | {_gauges(h.extra)} |"
        )
    return rows


def deadline_lines(services: dict[str, tuple[bool, ServiceHealth | None]]) -> list[str]:
    """The plant's deadline accounting (any service whose Health counts overruns): ticks late
    or skipped so far, the miss rate over its window, the oldest commands it applied."""
    lines = []
    for name, (_alive, sh) in services.items():
        x = sh.health.extra if sh is not None else {}
        if "overruns" not in x:
            continue
        rate = x.get("deadline_miss_rate")
        window = f"{100 * rate:.1f} % missed in the window, " if rate is not None else ""
        ages = ""
        if "joint_cmd_age_max_ticks" in x:
            ages = (
                f"; oldest command applied: joints {x['joint_cmd_age_max_ticks']:.0f}, "
                f"thrust {x.get('thrust_cmd_age_max_ticks', -1.0):.0f} ticks"
            )
        lines.append(
            f"**deadlines** ({name}) {window}{x['overruns']:.0f} late, "
            f"{x.get('skipped_ticks', 0.0):.0f} skipped in all{ages}"
        )
    return lines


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
    lines.extend(deadline_lines(signals.services()))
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
