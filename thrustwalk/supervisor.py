"""What ``thrustwalk up`` does when one of its processes exits or hangs (pure, no I/O).

A process that exits is started again after a backoff that doubles with each restart inside a
sliding window (``supervisor.backoff_initial_s`` up to ``backoff_max_s``); after
``max_restarts`` restarts inside ``window_s`` it stays down and the supervisor reports a fault.
Restarts are counted per process and reported in the supervisor's Health (``health/up``), so
``thrustwalk status`` and the dashboard show them. Times are the caller's monotonic seconds.

A process that runs but does not report (no Health within ``start_timeout_s`` of its start, or
none for ``silent_timeout_s`` after its last) is hung: deadlocked, frozen, starved. The
``Watchdog`` names it once; ``up`` kills it, and its exit then goes through the restart policy.
"""

from __future__ import annotations

import threading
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


class Watchdog:
    """Which running processes have stopped reporting Health (by PID, so a replacement starts
    with a clean slate and an old process's last reports do not count for it).

    Thread-safe: reports arrive on the bus's threads while the supervisor's loop asks."""

    def __init__(self, cfg: SupervisorConfig) -> None:
        self.cfg = cfg
        self._lock = threading.Lock()
        self._started: dict[int, tuple[str, float]] = {}  # pid -> (name, start time)
        self._last: dict[int, float] = {}  # pid -> time of its last report
        self._named: set[int] = set()

    def started(self, name: str, pid: int, now_s: float) -> None:
        """``name`` runs as ``pid`` since ``now_s``."""
        with self._lock:
            self._started[pid] = (name, now_s)

    def reported(self, pid: int, now_s: float) -> None:
        """A Health report from ``pid`` (ignored for a PID not started here)."""
        with self._lock:
            if pid in self._started:
                self._last[pid] = now_s

    def exited(self, pid: int) -> None:
        """``pid`` is gone: forget it."""
        with self._lock:
            self._started.pop(pid, None)
            self._last.pop(pid, None)

    def reporting(self) -> set[str]:
        """The processes whose current PID has reported at least once."""
        with self._lock:
            return {self._started[pid][0] for pid in self._last}

    def hung(self, now_s: float) -> list[tuple[str, int, str]]:
        """(name, pid, why) for each process newly found silent; each PID is named once."""
        out = []
        with self._lock:
            for pid, (name, since) in self._started.items():
                if pid in self._named:
                    continue
                last = self._last.get(pid)
                limit = self.cfg.start_timeout_s if last is None else self.cfg.silent_timeout_s
                quiet = now_s - (since if last is None else last)
                if limit > 0 and quiet > limit:
                    self._named.add(pid)
                    what = "no Health since its start" if last is None else "no Health"
                    out.append((name, pid, f"{what} for {quiet:.0f} s"))
        return out
