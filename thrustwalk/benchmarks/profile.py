"""``stack_profile``: where each process of the live stack spends its CPU.

``thrustwalk up`` with the trot and the CRD MPC (the stack ``stack_realtime`` measures), then,
one process at a time for ``window_s`` (``--window``):

* ``thread_cpu_percent``: CPU of its threads from ``/proc/<pid>/task`` (100 = one core), by
  thread name: ``python`` for every Python thread (Zenoh's callback threads among them), the
  others by their own names (Zenoh's runtime: ``tx``, ``rx``, ``net``, ``acc``, ``app``),
  which no Python profiler sees;
* py-spy attached at ``rate_hz`` samples per second. Each sample stops the process while
  py-spy reads its stacks (``--nonblocking`` missed most busy samples of the real-time threads
  here). Samples whose leaf is a wait (``WAITS``) are counted
  as ``waiting`` and left out of the shares; the others give ``lines``, the leaf frames with the
  largest shares (``"function (file:line)"``: native code a line calls, a Zenoh ``put``, a
  numpy matmul, a PyBullet step, counts to that line), and ``files``, the same summed by file.
  A leaf ``Thread.run (threading.py:…)`` is one of zenoh-python's callback threads in native
  code between two Python callbacks: handed each sample through a channel (``py-spy --native``:
  flume's ``recv``, ``thread::park``, the futex), woken, taking the GIL. It is CPU: those
  samples track the thread's ``/proc`` time, as a bare zenoh-python subscriber's cost does.

py-spy needs the right to read the process's memory (root, CAP_SYS_PTRACE or a permissive
``kernel.yama.ptrace_scope``); without it the entry says so.
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path
from typing import Any

from thrustwalk.benchmarks.procstat import CLK_TCK, PROC, parse_stat
from thrustwalk.benchmarks.realtime import TROT_CRD
from thrustwalk.experiments.live_stack import LiveStack

RATE_HZ = 100
TOP = 8
ROOT = Path(__file__).resolve().parents[2]  # the checkout: frames are shown relative to it
#: ``"function (path:line)"``; py-spy's raw format prints each frame so.
_FRAME = re.compile(r"^(?P<func>.*) \((?P<file>[^():]+):(?P<line>\d+)\)$")

#: Leaf frames that wait (a lock, an event, a selector, a sleep): not CPU, whatever the sampler
#: thought of the thread.
WAITS = frozenset({"Condition.wait", "Event.wait", "EpollSelector.select", "sleep", "Thread.join"})


def thread_ticks(pid: int) -> dict[str, int]:
    """utime + stime [clock ticks] of the process's live threads, summed by thread name
    (``python`` for the interpreter's, trailing ``-N`` dropped: ``rx-0``, ``rx-1`` -> ``rx``)."""
    out: dict[str, int] = {}
    for task in (PROC / str(pid) / "task").glob("*"):
        try:
            stat = parse_stat((task / "stat").read_text())
        except OSError:  # the thread ended
            continue
        comm = stat.comm
        name = "python" if comm.startswith("python") else re.sub(r"-\d+$", "", comm)
        out[name] = out.get(name, 0) + stat.own_ticks
    return out


def parse_collapsed(text: str) -> Counter[str]:
    """Samples per leaf frame of py-spy's ``--format raw`` output (``a;b;leaf count`` lines);
    malformed lines are skipped."""
    leaves: Counter[str] = Counter()
    for line in text.splitlines():
        stack, _, count = line.rpartition(" ")
        if not stack or not count.isdigit():
            continue
        leaves[stack.rsplit(";", 1)[-1].strip()] += int(count)
    return leaves


def short_frame(frame: str, root: Path) -> tuple[str, str]:
    """(``"function (file:line)"``, file) with the file relative to ``root`` or, for an
    installed package, from ``site-packages/`` on."""
    m = _FRAME.match(frame)
    if m is None:
        return frame, frame
    path = m["file"]
    if "site-packages/" in path:
        path = path.split("site-packages/", 1)[1]
    elif path.startswith(str(root) + "/"):
        path = path[len(str(root)) + 1 :]
    return f"{m['func']} ({path}:{m['line']})", path


def summarise(leaves: Counter[str], root: Path) -> dict[str, Any]:
    """The py-spy part of a process's entry (see the module docstring) from its leaf counts."""
    lines: Counter[str] = Counter()
    files: Counter[str] = Counter()
    waiting = 0
    for frame, n in leaves.items():
        line, path = short_frame(frame, root)
        if line.partition(" (")[0] in WAITS:
            waiting += n
            continue
        lines[line] += n
        files[path] += n
    total = sum(lines.values())
    share = (lambda n: round(n / total, 3)) if total else (lambda n: 0.0)
    return {
        "samples": total,
        "waiting": waiting,
        "lines": {k: share(n) for k, n in lines.most_common(TOP)},
        "files": {k: share(n) for k, n in files.most_common(TOP)},
    }


def profile_process(pid: int, window_s: int, rate_hz: int, py_spy: str) -> dict[str, Any]:
    """One process's entry: its threads' CPU over the ``window_s`` py-spy samples it."""
    t0, ticks0 = time.monotonic(), thread_ticks(pid)
    leaves = sample(pid, window_s, rate_hz, py_spy)
    wall_s, ticks1 = time.monotonic() - t0, thread_ticks(pid)
    used = {name: n - ticks0.get(name, 0) for name, n in ticks1.items()}
    cpu = {
        name: round(n / CLK_TCK / wall_s * 100.0, 1)
        for name, n in sorted(used.items(), key=lambda kv: -kv[1])
    }
    return {"thread_cpu_percent": cpu, **summarise(leaves, ROOT)}


def sample(pid: int, window_s: int, rate_hz: int, py_spy: str) -> Counter[str]:
    """py-spy on ``pid`` for ``window_s`` seconds (it takes whole ones); its leaf counts
    (RuntimeError with py-spy's words when it could not attach)."""
    with tempfile.TemporaryDirectory(prefix="thrustwalk-profile-") as tmp:
        out = Path(tmp) / "stacks.txt"
        argv = [py_spy, "record", "--pid", str(pid), "--rate", str(rate_hz)]
        argv += ["--duration", str(window_s), "--format", "raw", "--output", str(out)]
        done = subprocess.run(
            argv, capture_output=True, text=True, timeout=window_s + 60.0, check=False
        )
        if done.returncode != 0 or not out.exists():
            raise RuntimeError(f"py-spy exited {done.returncode}: {done.stderr.strip()[-300:]}")
        return parse_collapsed(out.read_text(encoding="utf-8", errors="replace"))


def py_spy_path() -> str | None:
    """The py-spy beside this interpreter (the project's venv), else on ``PATH``."""
    beside = Path(sys.executable).with_name("py-spy")
    return str(beside) if beside.exists() else shutil.which("py-spy")


def run_profile(window_s: int, warmup_s: float, rate_hz: int = RATE_HZ) -> dict[str, Any]:
    """``stack_profile``: every process of ``up`` sampled in turn (see the module docstring)."""
    py_spy = py_spy_path()
    if py_spy is None:
        return {"stack_profile": {"error": "py-spy is not installed (./dev setup installs it)"}}
    out: dict[str, Any] = {"window_s": window_s, "rate_hz": rate_hz}
    with LiveStack(TROT_CRD) as stack:
        time.sleep(warmup_s)
        for name, pid in sorted(stack.pids().items()):
            stack.check_running()
            try:
                out[name] = profile_process(pid, window_s, rate_hz, py_spy)
            except (RuntimeError, subprocess.TimeoutExpired) as err:
                out[name] = {"error": str(err)}
    return {"stack_profile": out}


def bench_profile(args: argparse.Namespace) -> dict[str, Any]:
    """``stack_profile`` with ``--window`` seconds per process (whole ones, at least 1) after
    ``--warmup``."""
    return run_profile(window_s=max(1, round(args.window)), warmup_s=args.warmup)
