"""How the OS schedules each process of the realtime stack (applied by ``shared.scheduling``)."""

from __future__ import annotations

from typing import Annotated, Literal

import msgspec

from shared.config.base import Config

Policy = Literal["other", "fifo", "rr"]


class ProcessScheduling(Config, frozen=True, kw_only=True):
    """One process: a Linux scheduling policy for all its threads, and a nice value.

    ``fifo`` / ``rr`` are the real-time policies (SCHED_FIFO / SCHED_RR) at ``priority``
    (1-99, higher runs first); a real-time thread runs before every SCHED_OTHER thread of the
    machine. ``nice`` (-20..19, lower runs more) is the SCHED_OTHER priority: the one used
    with ``other``, and the fallback when the real-time policy is not permitted.
    """

    policy: Policy = "other"
    priority: Annotated[int, msgspec.Meta(ge=0, le=99)] = 0
    nice: Annotated[int, msgspec.Meta(ge=-20, le=19)] = 0

    def __post_init__(self) -> None:
        if (self.policy == "other") != (self.priority == 0):
            raise ValueError("scheduling: priority 1-99 with fifo or rr, 0 with other")


class SchedulingConfig(Config, frozen=True, kw_only=True):
    """Per process name (``sim``, ``gait``, ...): how the OS schedules it, in realtime only.

    A process without an entry keeps what it was started with. Lockstep has no deadlines and
    leaves every process alone. ``rt_watchdog_s``: a real-time thread that runs this long
    without blocking gets SIGXCPU (exit -24), and SIGKILL at twice that (RLIMIT_RTTIME), so a
    runaway loop cannot hold a core against the rest of the machine (0: no limit).
    """

    enabled: bool = True
    rt_watchdog_s: Annotated[float, msgspec.Meta(ge=0.0)] = 1.0
    processes: dict[str, ProcessScheduling] = msgspec.field(default_factory=dict)
