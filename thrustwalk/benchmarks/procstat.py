"""CPU time of processes from ``/proc`` (Linux): per process group and per process tree.

``utime + stime`` of every live member plus ``cutime + cstime`` (what its reaped children
used), in seconds. A service started by the launcher leads its own process group, so its group
is the service and whatever it started itself. Threads are counted in their process's times.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

PROC = Path("/proc")
CLK_TCK = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100


@dataclass(frozen=True)
class ProcStat:
    """The fields of ``/proc/<pid>/stat`` this module reads."""

    pid: int
    comm: str
    ppid: int
    pgid: int
    ticks: int  # utime + stime + cutime + cstime, in clock ticks
    state: str = ""  # R, S, D, Z (a zombie: exited, not yet reaped), ...
    own_ticks: int = 0  # utime + stime: a thread's own (cutime and cstime are its process's)

    @property
    def cpu_s(self) -> float:
        """``ticks`` in seconds."""
        return self.ticks / CLK_TCK


def parse_stat(text: str) -> ProcStat:
    """Parse one ``/proc/<pid>/stat`` line (``comm`` may hold spaces and parentheses)."""
    head, _, rest = text.rpartition(")")
    pid_text, _, comm = head.partition(" (")
    fields = rest.split()
    # fields[0] is field 3 (state): ppid = 4, pgrp = 5, utime = 14 .. cstime = 17
    ppid, pgid = int(fields[1]), int(fields[2])
    ticks = sum(int(f) for f in fields[11:15])
    own = int(fields[11]) + int(fields[12])
    return ProcStat(int(pid_text), comm, ppid, pgid, ticks, fields[0], own)


def read_stat(pid: int) -> ProcStat | None:
    """The process's stat, or None once it is gone."""
    try:
        return parse_stat((PROC / str(pid) / "stat").read_text())
    except (OSError, ValueError, IndexError):
        return None


def all_stats() -> list[ProcStat]:
    """Every process's stat (those that exit while reading are left out)."""
    out = []
    for entry in PROC.iterdir():
        if entry.name.isdigit():
            stat = read_stat(int(entry.name))
            if stat is not None:
                out.append(stat)
    return out


def cmdline(pid: int) -> list[str]:
    """The process's argv ([] once it is gone)."""
    try:
        raw = (PROC / str(pid) / "cmdline").read_bytes()
    except OSError:
        return []
    return [a.decode(errors="replace") for a in raw.split(b"\0") if a]


def children(pid: int, stats: Iterable[ProcStat] | None = None) -> list[ProcStat]:
    """Direct children of ``pid``."""
    return [s for s in (stats if stats is not None else all_stats()) if s.ppid == pid]


def descendants(pid: int, stats: Iterable[ProcStat] | None = None) -> list[ProcStat]:
    """Every process below ``pid`` in the process tree (not ``pid`` itself)."""
    snapshot = list(stats if stats is not None else all_stats())
    by_parent: dict[int, list[ProcStat]] = {}
    for s in snapshot:
        by_parent.setdefault(s.ppid, []).append(s)
    out: list[ProcStat] = []
    todo = [pid]
    while todo:
        for child in by_parent.get(todo.pop(), []):
            out.append(child)
            todo.append(child.pid)
    return out


class CpuMeter:
    """CPU seconds of named sets of processes between ``start`` and ``stop``.

    Each set is a function from a ``/proc`` snapshot to its member processes. A member that
    appears after ``start`` counts from zero (it was born inside the window); one that exits
    before ``stop`` is lost unless its parent reaped it (then it is in the parent's cutime).
    """

    def __init__(self, groups: dict[str, Callable[[list[ProcStat]], list[ProcStat]]]) -> None:
        self._groups = groups
        self._start: dict[str, dict[int, int]] = {}
        self._t0 = 0.0
        self.wall_s = 0.0

    def _snapshot(self) -> dict[str, dict[int, int]]:
        stats = all_stats()
        return {name: {s.pid: s.ticks for s in pick(stats)} for name, pick in self._groups.items()}

    def start(self, now_s: float) -> None:
        """Take the starting snapshot at wall time ``now_s``."""
        self._start = self._snapshot()
        self._t0 = now_s

    def stop(self, now_s: float) -> dict[str, float]:
        """CPU percent of one core per set over the window (100 = one core busy)."""
        end = self._snapshot()
        self.wall_s = max(now_s - self._t0, 1e-9)
        out = {}
        for name, members in end.items():
            before = self._start.get(name, {})
            ticks = sum(t - before.get(pid, 0) for pid, t in members.items())
            out[name] = round(100.0 * ticks / CLK_TCK / self.wall_s, 1)
        return out


def group_members(pgid: int) -> Callable[[list[ProcStat]], list[ProcStat]]:
    """A ``CpuMeter`` set: every process of process group ``pgid``."""
    return lambda stats: [s for s in stats if s.pgid == pgid]


def tree_members(
    root: int, keep: Callable[[ProcStat], bool] = lambda _s: True
) -> Callable[[list[ProcStat]], list[ProcStat]]:
    """A ``CpuMeter`` set: the processes below ``root`` for which ``keep`` is true."""
    return lambda stats: [s for s in descendants(root, stats) if keep(s)]
