"""Put a service's threads under its configured scheduling: real time for the control chain.

On a robot's computer the loop that talks to the plant and the controllers that close it must
never wait behind a logger, a dashboard or a browser. ``apply_scheduling`` gives every thread
of the calling process the policy of ``scheduling.processes[name]`` (SCHED_FIFO / SCHED_RR at a
priority, or SCHED_OTHER at a nice value). ``shared.runtime`` calls it once the service is
built, so the heavy start-up (imports, models, the physics world) runs at the default priority
and cannot starve the machine. Threads started later inherit the policy from the thread that
starts them. Realtime only: lockstep has no deadlines and leaves every process alone.

A real-time policy needs root, CAP_SYS_NICE or an RLIMIT_RTPRIO at least the priority; without
it the process falls back to its nice value (a negative one needs the same rights), and one log
line says what it runs with. Scheduling never stops a service from starting.

Before a real-time policy, RLIMIT_RTTIME is set to ``rt_watchdog_s`` (SIGXCPU) and twice that
(SIGKILL): the kernel's own limit on real-time CPU (``sched_rt_runtime_us``) may be off, and a
thread that stops blocking would otherwise hold a core against everything else.
"""

from __future__ import annotations

import contextlib
import logging
import os
import resource
from collections.abc import Callable

from shared.config import StackConfig
from shared.config.scheduling import ProcessScheduling, SchedulingConfig

log = logging.getLogger(__name__)

POLICIES = {"other": os.SCHED_OTHER, "fifo": os.SCHED_FIFO, "rr": os.SCHED_RR}
POLICY_NAMES = {v: k for k, v in POLICIES.items()}


def thread_ids(pid: int | str = "self") -> list[int]:
    """The thread ids of process ``pid`` (empty when it is gone)."""
    try:
        return sorted(int(t) for t in os.listdir(f"/proc/{pid}/task"))
    except FileNotFoundError:
        return []


def _each_thread(apply: Callable[[int], None]) -> int:
    """Call ``apply(tid)`` for every thread of this process, again for threads that appeared
    meanwhile; the number of threads done. PermissionError propagates; a thread that ended
    in between is skipped."""
    done: set[int] = set()
    for _ in range(5):
        todo = [t for t in thread_ids() if t not in done]
        if not todo:
            break
        for tid in todo:
            with contextlib.suppress(ProcessLookupError):
                apply(tid)
            done.add(tid)
    return len(done)


def _set_nice(nice: int) -> int:
    return _each_thread(lambda tid: os.setpriority(os.PRIO_PROCESS, tid, nice))


def _set_realtime(policy: int, priority: int) -> int:
    return _each_thread(lambda tid: os.sched_setscheduler(tid, policy, os.sched_param(priority)))


def _set_watchdog(seconds: float) -> None:
    if seconds <= 0:
        return
    soft = int(seconds * 1e6)
    _, hard_now = resource.getrlimit(resource.RLIMIT_RTTIME)
    hard = 2 * soft if hard_now == resource.RLIM_INFINITY else min(2 * soft, hard_now)
    resource.setrlimit(resource.RLIMIT_RTTIME, (min(soft, hard), hard))


def describe(want: ProcessScheduling) -> str:
    """``SCHED_FIFO 50`` / ``nice -5``."""
    if want.policy == "other":
        return f"nice {want.nice}"
    return f"SCHED_{want.policy.upper()} {want.priority}"


def apply_scheduling(name: str, cfg: SchedulingConfig) -> tuple[bool, str]:
    """Schedule this process's threads as configured for ``name``: (as asked?, what it runs with).

    (True, "") when ``name`` has no entry or scheduling is off; never raises.
    """
    want = cfg.processes.get(name)
    if not cfg.enabled or want is None:
        return True, ""
    if want.policy != "other":
        try:
            _set_watchdog(cfg.rt_watchdog_s)
            n = _set_realtime(POLICIES[want.policy], want.priority)
            return True, f"{describe(want)} on {n} threads (watchdog {cfg.rt_watchdog_s:g} s)"
        except OSError as err:
            refused = f"{describe(want)} not permitted ({err.strerror}; needs CAP_SYS_NICE)"
    else:
        refused = ""
    try:
        n = _set_nice(want.nice)
    except OSError as err:
        reason = f"nice {want.nice} not permitted ({err.strerror})"
        fallback = f"{refused}; {reason}" if refused else reason
        return False, f"{fallback}: default scheduling"
    if refused:
        return False, f"{refused}: nice {want.nice} on {n} threads instead"
    return True, f"nice {want.nice} on {n} threads"


def thread_scheduling(pid: int) -> dict[str, int]:
    """How the threads of ``pid`` are scheduled now: ``{"SCHED_FIFO 50": 12, "nice 0": 3}``."""
    out: dict[str, int] = {}
    for tid in thread_ids(pid):
        try:
            policy = os.sched_getscheduler(tid) & ~getattr(os, "SCHED_RESET_ON_FORK", 0)
            if policy in (os.SCHED_FIFO, os.SCHED_RR):
                prio = os.sched_getparam(tid).sched_priority
                key = f"SCHED_{POLICY_NAMES[policy].upper()} {prio}"
            else:
                key = f"nice {os.getpriority(os.PRIO_PROCESS, tid)}"
        except (ProcessLookupError, PermissionError):
            continue
        out[key] = out.get(key, 0) + 1
    return out


def schedule_service(name: str, cfg: StackConfig) -> None:
    """``apply_scheduling`` for service ``name`` when the stack runs in realtime; one log line."""
    if cfg.lockstep.enabled:
        return
    as_asked, how = apply_scheduling(name, cfg.scheduling)
    if how:
        (log.info if as_asked else log.warning)("scheduling: %s", how)
