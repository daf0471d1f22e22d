"""A service's threads get their configured scheduling, or one line saying what they run with.

Each case runs in a child interpreter (the policy cannot be undone without privileges): it
starts a thread before and one after ``apply_scheduling`` and prints what the threads got.
"""

from __future__ import annotations

import json
import os
import resource
import shutil
import subprocess
import sys
from typing import Any

import msgspec
import pytest

from shared.config import load_stack
from shared.config.scheduling import ProcessScheduling, SchedulingConfig
from shared.scheduling import apply_scheduling, describe, schedule_service, thread_scheduling

CHILD = """
import json, os, resource, sys, threading
from shared.config.scheduling import ProcessScheduling, SchedulingConfig
from shared.scheduling import apply_scheduling, thread_scheduling
stop = threading.Event()
threading.Thread(target=stop.wait, daemon=True).start()  # before: must be covered
cfg = SchedulingConfig(processes={"svc": ProcessScheduling(**json.loads(sys.argv[1]))})
as_asked, how = apply_scheduling("svc", cfg)
threading.Thread(target=stop.wait, daemon=True).start()  # after: inherits
print(json.dumps({
    "as_asked": as_asked, "how": how, "threads": thread_scheduling(os.getpid()),
    "rttime": resource.getrlimit(resource.RLIMIT_RTTIME),
}))
stop.set()
"""


def _child(want: dict[str, Any], prefix: tuple[str, ...] = ()) -> dict[str, Any]:
    out = subprocess.run(
        [*prefix, sys.executable, "-c", CHILD, json.dumps(want)],
        capture_output=True,
        text=True,
        check=True,
        timeout=60,
        env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)},
    )
    got: dict[str, Any] = json.loads(out.stdout)
    return got


def _may_use_realtime() -> bool:
    """CAP_SYS_NICE (bit 23 of the effective capabilities) or an RLIMIT_RTPRIO of 10."""
    with open("/proc/self/status", encoding="ascii") as f:
        caps = next(int(line.split()[1], 16) for line in f if line.startswith("CapEff:"))
    rtprio = resource.getrlimit(resource.RLIMIT_RTPRIO)[0]
    return bool(caps >> 23 & 1) or rtprio == resource.RLIM_INFINITY or rtprio >= 10


def test_no_entry_or_disabled_leaves_the_process_alone() -> None:
    cfg = SchedulingConfig(processes={"sim": ProcessScheduling(policy="fifo", priority=50)})
    assert apply_scheduling("recorder", cfg) == (True, "")
    assert apply_scheduling("sim", SchedulingConfig(enabled=False, processes={})) == (True, "")
    disabled = msgspec.structs.replace(cfg, enabled=False)
    assert apply_scheduling("sim", disabled) == (True, "")


def test_lockstep_stacks_are_never_rescheduled() -> None:
    before = thread_scheduling(os.getpid())
    cfg = load_stack(["scheduling.processes.pytest={policy: other, nice: 19}"])
    assert cfg.lockstep.enabled
    schedule_service("pytest", cfg)
    assert thread_scheduling(os.getpid()) == before


def test_the_shipped_config_puts_the_control_chain_first() -> None:
    procs = load_stack().scheduling.processes
    chain = [procs[n] for n in ("sim", "gait", "mpc", "crd")]
    assert all(p.policy == "fifo" for p in chain)
    assert [p.priority for p in chain] == sorted((p.priority for p in chain), reverse=True)
    assert "recorder" not in procs and "dashboard" not in procs


def test_priority_goes_with_the_policy() -> None:
    with pytest.raises(ValueError, match="priority"):
        ProcessScheduling(policy="fifo", priority=0)
    with pytest.raises(ValueError, match="priority"):
        ProcessScheduling(policy="other", priority=10)
    assert describe(ProcessScheduling(policy="rr", priority=5)) == "SCHED_RR 5"
    assert describe(ProcessScheduling(nice=3)) == "nice 3"


def test_nice_reaches_every_thread() -> None:
    got = _child({"nice": 7})
    assert got["as_asked"] and got["how"].startswith("nice 7 on ")
    assert got["threads"] == {"nice 7": 3}, got


@pytest.mark.skipif(not _may_use_realtime(), reason="no right to real-time scheduling here")
def test_fifo_reaches_every_thread_with_a_watchdog() -> None:
    got = _child({"policy": "fifo", "priority": 10, "nice": -5})
    assert got["as_asked"], got
    assert got["threads"] == {"SCHED_FIFO 10": 3}, got
    assert got["rttime"] == [1_000_000, 2_000_000]


@pytest.mark.skipif(shutil.which("setpriv") is None, reason="needs setpriv (util-linux)")
def test_without_the_right_it_falls_back_and_says_so() -> None:
    drop = ("setpriv", "--bounding-set", "-sys_nice")
    got = _child({"policy": "fifo", "priority": 10, "nice": 3}, prefix=drop)
    assert not got["as_asked"]
    assert "SCHED_FIFO 10 not permitted" in got["how"] and "nice 3 on 2 threads" in got["how"]
    assert got["threads"] == {"nice 3": 3}, got
    got = _child({"policy": "fifo", "priority": 10, "nice": -5}, prefix=drop)
    assert not got["as_asked"] and got["how"].endswith("default scheduling"), got
