"""What ``thrustwalk up`` does when one of its processes exits: the restart policy (pure, no I/O).

A process that exits is started again after a backoff that doubles with each restart inside a
sliding window (``supervisor.backoff_initial_s`` up to ``backoff_max_s``); after
``max_restarts`` restarts inside ``window_s`` it stays down and the supervisor reports a fault.
Restarts are counted per process and reported in the supervisor's Health (``health/up``), so
``thrustwalk status`` and the dashboard show them. Times are the caller's monotonic seconds.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from shared.config.stack import SupervisorConfig

Status = Literal["ok", "degraded", "fault"]


@dataclass
class _Record:
    restarts_s: list[float] = field(default_factory=list)  # when each restart was scheduled
    total: int = 0
    last_code: int | None = None
    restart_at_s: float | None = None
    given_up: bool = False


class RestartPolicy:
    """Per-process restart bookkeeping: when to start an exited process again, or never."""

    def __init__(self, cfg: SupervisorConfig) -> None:
        self.cfg = cfg
        self._records: dict[str, _Record] = {}

    def on_exit(self, name: str, code: int, now_s: float) -> float | None:
        """Record that ``name`` exited with ``code``; the time to restart it, or None (given up)."""
        rec = self._records.setdefault(name, _Record())
        rec.last_code = code
        rec.restarts_s = [t for t in rec.restarts_s if now_s - t < self.cfg.window_s]
        if not self.cfg.restart or len(rec.restarts_s) >= self.cfg.max_restarts:
            rec.given_up, rec.restart_at_s = True, None
            return None
        delay = min(self.cfg.backoff_max_s, self.cfg.backoff_initial_s * 2.0 ** len(rec.restarts_s))
        rec.restarts_s.append(now_s)
        rec.total += 1
        rec.restart_at_s = now_s + delay
        return rec.restart_at_s

    def due(self, now_s: float) -> list[str]:
        """The processes whose restart time has come (each returned once)."""
        out = []
        for name, rec in self._records.items():
            if rec.restart_at_s is not None and now_s >= rec.restart_at_s:
                rec.restart_at_s = None
                out.append(name)
        return out

    def restarts(self) -> dict[str, int]:
        """Restarts so far per process."""
        return {name: rec.total for name, rec in self._records.items()}

    def health(self, now_s: float) -> tuple[Status, str]:
        """``fault`` when a process stays down, ``degraded`` while one restarted recently."""
        down = [n for n, r in self._records.items() if r.given_up]
        if down:
            return "fault", "down after too many restarts: " + ", ".join(
                f"{n} (exit {self._records[n].last_code})" for n in sorted(down)
            )
        recent = {
            n: r
            for n, r in self._records.items()
            if any(now_s - t < self.cfg.window_s for t in r.restarts_s)
        }
        if recent:
            return "degraded", "restarted: " + ", ".join(
                f"{n} x{r.total} (last exit {r.last_code})" for n, r in sorted(recent.items())
            )
        return "ok", ""
