"""The eval figures (matplotlib, Agg backend; imported only when a plot is drawn)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from thrustwalk.experiments.results import EvalResult, SweepMetrics
from thrustwalk.metrics import Trace

_AFTER_FALL_S = 0.3  # a fallen trace is drawn this long past its fall
_WRAP_RAD = math.pi / 2

#: One colour per controller, the same in every figure.
COLORS = {
    "none": "tab:gray",
    "nominal": "tab:blue",
    "crd": "tab:red",
    "crd_before": "tab:orange",
    "crd_after": "tab:red",
}
LABELS = {
    "none": "legs only",
    "nominal": "nominal MPC",
    "crd": "CRD MPC",
    "crd_before": "CRD MPC (shipped model)",
    "crd_after": "CRD MPC (fine-tuned)",
}


def _pyplot() -> Any:
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    return plt


def plot_roll(
    path: Path,
    traces: dict[str, Trace],
    *,
    title: str,
    window_s: tuple[float, float] | None = None,
    band_deg: float | None = None,
    fall_times_s: dict[str, float | None] | None = None,
) -> Path:
    """Roll [deg] against sim time for each controller; the push window shaded, the band dashed."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(10, 4.5))
    if window_s is not None:
        ax.axvspan(*window_s, color="gold", alpha=0.3, label="push")
    if band_deg is not None:
        for sign in (1, -1):
            ax.axhline(sign * band_deg, color="black", lw=0.8, ls="--")
        ax.plot([], [], color="black", lw=0.8, ls="--", label=f"recovery band ±{band_deg:g}°")
    peak = 0.0
    for name, tr in traces.items():
        fall = (fall_times_s or {}).get(name)
        end = math.inf if fall is None else fall + _AFTER_FALL_S  # then it lies on its side
        n = next(
            (
                i
                for i, (x, r) in enumerate(zip(tr.t_s, tr.roll_rad, strict=True))
                if x > end or abs(r) > _WRAP_RAD
            ),
            len(tr.t_s),
        )  # and past ±90° roll only wraps around ±180°
        t = tr.t_s[:n]
        roll = [math.degrees(r) for r in tr.roll_rad[:n]]
        label = LABELS.get(name, name) + ("" if fall is None else f" (fell at {fall:.2f} s)")
        ax.plot(t, roll, color=COLORS.get(name), lw=1.1, label=label)
        if fall is not None:
            ax.axvline(fall, color=COLORS.get(name), lw=0.8, ls=":")
        else:
            peak = max([peak, *map(abs, roll)])
    ax.set_xlabel("sim time [s]")
    ax.set_ylabel("roll [deg]")
    lim = 4 * band_deg if band_deg else min(max(1.4 * peak, 5.0), 60.0)
    ax.set_ylim(-lim, lim)
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper right")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_sweep(path: Path, result: EvalResult) -> Path:
    """Success rate against force: all directions (left), and per direction (right, 2x2)."""
    plt = _pyplot()
    fig = plt.figure(figsize=(12, 4.8))
    grid = fig.add_gridspec(2, 4)
    main = fig.add_subplot(grid[:, :2])
    small = [fig.add_subplot(grid[i, 2 + j]) for i in range(2) for j in range(2)]
    directions: list[str] = []
    for name, ctrl in result.controllers.items():
        m = ctrl.metrics
        if not isinstance(m, SweepMetrics):
            continue
        forces = [float(f) for f in m.by_force]
        style = {"color": COLORS.get(name), "marker": "o", "label": LABELS.get(name, name)}
        main.plot(forces, list(m.by_force.values()), lw=1.6, **style)
        directions = directions or list(m.by_direction)
        for ax, d in zip(small, directions, strict=False):
            rates = [m.by_force_direction[f][d] for f in m.by_force]
            ax.plot(forces, rates, lw=1.2, ms=3, **style)
            ax.set_title(f"push {d}", fontsize=8)
    main.set_xlabel("push force [N] (0.5 s)")
    main.set_ylabel("success rate (recovered, no fall)")
    main.set_ylim(-0.05, 1.05)
    main.grid(alpha=0.3)
    main.legend(fontsize=8)
    main.set_title(result.title, fontsize=8)
    for ax in small:
        ax.set_ylim(-0.05, 1.05)
        ax.grid(alpha=0.3)
        ax.tick_params(labelsize=7)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
