"""Tables of an EvalResult: one per eval kind, as Markdown or as aligned text."""

from __future__ import annotations

from collections.abc import Sequence

from thrustwalk.experiments.plots import LABELS
from thrustwalk.experiments.results import (
    ControllerResult,
    EvalResult,
    GaitMetrics,
    PushMetrics,
    SweepMetrics,
    TransferMetrics,
)

Row = list[str]


def _f(value: float | None, digits: int = 2) -> str:
    return "–" if value is None else f"{value:.{digits}f}"


def _fell(fell: bool, at: float | None) -> str:
    return f"yes ({at:.2f} s)" if fell and at is not None else ("yes" if fell else "no")


def _axes(values: Sequence[float] | None) -> str:
    return "–" if values is None else " / ".join(f"{v:.2f}" for v in values)


def _name(name: str) -> str:
    return f"{LABELS.get(name, name)} (`{name}`)"


def _row(name: str, c: ControllerResult) -> Row | None:
    m = c.metrics
    if isinstance(m, PushMetrics):
        return [
            _name(name),
            _fell(m.fell, m.fall_time_s),
            "yes" if m.recovered else "no",
            _f(m.recovery_time_s),
            _f(m.max_roll_deg, 1),
            _f(m.pre_push_max_roll_deg, 1),
        ]
    if isinstance(m, SweepMetrics):
        return [
            _name(name),
            f"{m.success_rate:.3f} ({m.n_recovered}/{m.n_episodes})",
            str(m.n_fell),
            *(f"{v:.2f}" for v in m.by_force.values()),
        ]
    if isinstance(m, GaitMetrics):
        return [
            _name(name),
            _f(m.roll_rmse_deg),
            _f(m.pitch_rmse_deg),
            _f(m.max_abs_roll_deg, 1),
            _f(m.mean_thrust_n),
            _fell(m.fell, m.fall_time_s),
            _f(m.forward_distance_m),
        ]
    if isinstance(m, TransferMetrics):
        cl = m.closed_loop
        return [
            _name(name),
            _axes(m.offline_rmse_rad_s2),
            _axes(m.offline_reduction_pct),
            _f(cl.roll_rmse_deg) if cl else "–",
            _fell(cl.fell, cl.fall_time_s) if cl else "–",
        ]
    return None


def _header(result: EvalResult) -> Row:
    kind = result.eval
    if kind == "push":
        return [
            "controller",
            "fell",
            "recovered",
            "recovery time [s]",
            "max abs(roll) after onset [deg]",
            "before onset [deg]",
        ]
    if kind == "sweep":
        forces: list[str] = []
        for c in result.controllers.values():
            if isinstance(c.metrics, SweepMetrics):
                forces = [f"{f} N" for f in c.metrics.by_force]
                break
        return ["controller", "success rate", "falls", *forces]
    if kind == "transfer":
        return [
            "model",
            "ω̇ RMSE roll/pitch/yaw [rad/s²]",
            "reduction vs nominal [%]",
            "cat roll RMSE [deg]",
            "fell",
        ]
    return [
        "controller",
        "roll RMSE [deg]",
        "pitch RMSE [deg]",
        "max abs(roll) [deg]",
        "mean thrust [N]",
        "fell",
        "distance [m]",
    ]


def rows(result: EvalResult) -> tuple[Row, list[Row]]:
    """(header, one row per controller); a controller that failed gets its error."""
    head = [*_header(result), "seeds", "config_hash"]
    out: list[Row] = []
    for name, c in result.controllers.items():
        row = _row(name, c)
        if row is None:
            row = [_name(name), "not run (below)", *(["–"] * (len(head) - 4))]
        out.append([*row, ",".join(map(str, c.seeds)), f"`{c.config_hash}`"])
    return head, out


def models(result: EvalResult) -> list[str]:
    """One line per CRD checkpoint the result ran."""
    return [
        f"{name}: CRD model {m['model_id']} ({m['path']}, sha256 {m['sha256']})"
        for name, c in result.controllers.items()
        if (m := c.model) is not None
    ]


def errors(result: EvalResult) -> list[str]:
    """One line per controller that failed, entirely or in some episodes."""
    return [f"{name}: {c.error}" for name, c in result.controllers.items() if c.error]


def markdown(result: EvalResult) -> str:
    """The result's table in Markdown, then its failures."""
    head, body = rows(result)
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(r) + " |" for r in body]
    lines += ["", *(f"- **failed** {e}" for e in errors(result))] if errors(result) else []
    lines += ["", *(f"- {m}" for m in models(result))] if models(result) else []
    return "\n".join(lines)


def text_summary(result: EvalResult) -> str:
    """Title, aligned table, checks and wall time, for the terminal."""
    head, body = rows(result)
    table = [[cell.replace("`", "") for cell in r] for r in [head, *body]]
    widths = [max(len(r[i]) for r in table if i < len(r)) for i in range(len(head))]
    lines = [result.title]
    lines += ["  ".join(c.ljust(w) for c, w in zip(r, widths, strict=False)) for r in table]
    lines += [f"FAILED {e}" for e in errors(result)]
    lines += models(result)
    lines += [f"check {k}: {'PASS' if v else 'FAIL'}" for k, v in result.checks.items()]
    lines += [*result.notes, f"wall time {result.wall_s:.0f} s ({result.backend} backend)"]
    return "\n".join(lines)
