"""The realtime stack exactly as a user starts it (``thrustwalk up``), as one child process group.

``LiveStack`` runs ``python -m thrustwalk.cli.main up --set ...`` in a session of its own, on a
private router port, robot name and dashboard ports (so it never meets another stack on the
same machine), waits until every process holds its liveliness token, and opens a Bus for the
caller. ``up`` starts each service in its own process group; ``pids()`` finds them as ``up``'s
children. ``stop()`` stops ``up`` (which stops its services), then kills whatever is left of
every group it saw, and checks that no process of this stack remains. ``up`` watches this
process: if it dies without stopping the stack, ``up`` stops it.
"""

from __future__ import annotations

import collections
import contextlib
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from types import TracebackType
from typing import TextIO

from shared.bus import Bus
from shared.config import CONFIGS_DIR, StackConfig, load_stack
from shared.launcher import MODULES, free_port, signal_group, wait_for_tcp
from shared.messages import Health
from shared.parent import PARENT_ENV
from thrustwalk.benchmarks.procstat import all_stats, children, cmdline

#: ``python -m MODULE`` -> process name (the launcher's table, inverted).
_NAMES = {module: name for name, module in MODULES.items()}


class LiveStackError(RuntimeError):
    """The stack did not come up, or a process of it exited while it was in use."""


def process_name(argv: list[str]) -> str | None:
    """The stack process name of a ``python -m MODULE ...`` command line (None: not one)."""
    if "-m" not in argv:
        return None
    module = argv[argv.index("-m") + 1] if argv.index("-m") + 1 < len(argv) else ""
    if module in _NAMES:
        return _NAMES[module]
    if module.startswith("services."):
        return module.removeprefix("services.")
    return None


class LiveStack:
    """``thrustwalk up`` (realtime) on private ports; see the module docstring."""

    def __init__(
        self,
        overrides: Sequence[str],
        *,
        robot: str = "live",
        log_out: TextIO | None = None,
        alive_timeout_s: float = 180.0,
        configs_dir: Path = CONFIGS_DIR,
    ) -> None:
        """``overrides``: ``--set`` texts on top of the private endpoint, robot and ports."""
        self.endpoint = f"tcp/127.0.0.1:{free_port()}"
        self.dashboard_port = free_port()
        self._tmp = Path(tempfile.mkdtemp(prefix="thrustwalk-live-"))
        self.sets = [
            f"zenoh.router_endpoint={self.endpoint}",
            f"robot={robot}",
            f"dashboard.port={self.dashboard_port}",
            f"dashboard.rerun_grpc_port={free_port()}",
            f"dashboard.rerun_web_port={free_port()}",
            f"recorder.out_dir={self._tmp}",
            *overrides,
        ]
        #: The config every process loads (``up`` prepends ``lockstep.enabled=false``).
        self.configs_dir = configs_dir
        self.cfg: StackConfig = load_stack(
            ["lockstep.enabled=false", *self.sets], configs_dir=configs_dir
        )
        self._log_out = log_out
        self._alive_timeout_s = alive_timeout_s
        self.tail: collections.deque[str] = collections.deque(maxlen=200)
        self._proc: subprocess.Popen[str] | None = None
        self._pump: threading.Thread | None = None
        self._exit = contextlib.ExitStack()
        self._seen: dict[str, int] = {}
        self.bus: Bus | None = None

    @property
    def url(self) -> str:
        """The dashboard's address."""
        return f"http://127.0.0.1:{self.dashboard_port}"

    def argv(self) -> list[str]:
        """The ``up`` command line."""
        sets = [a for s in self.sets for a in ("--set", s)]
        up = [sys.executable, "-m", "thrustwalk.cli.main", "up", "--configs", str(self.configs_dir)]
        return [*up, *sets]

    # ------------------------------------------------------------------ start / stop

    def __enter__(self) -> LiveStack:
        """Start; stop again if the start fails."""
        try:
            self.start()
        except BaseException:
            self.stop()
            raise
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        """Stop everything."""
        left = self.stop()
        if left and exc is None:
            raise LiveStackError(f"processes left after stop (killed): {left}")

    def start(self) -> None:
        """Run ``up``, join its router, wait until every process is alive."""
        self._proc = subprocess.Popen(
            self.argv(),
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            env={**os.environ, "PYTHONUNBUFFERED": "1", PARENT_ENV: str(os.getpid())},
            start_new_session=True,
        )
        self._pump = threading.Thread(target=self._read_output, daemon=True)
        self._pump.start()
        wait_for_tcp(self.endpoint, 60.0)
        self.bus = self._exit.enter_context(Bus.open(self.cfg.zenoh, self.cfg.robot))
        missing = self.bus.wait_alive(
            set(self.cfg.processes), self._alive_timeout_s, abort=self.exited
        )
        if missing or self.exited():
            raise LiveStackError(
                f"not alive: {sorted(missing)}; up exited: {self.exited()}\n" + self.log_tail()
            )
        self.pids()

    def _read_output(self) -> None:
        assert self._proc is not None and self._proc.stdout is not None
        for raw in self._proc.stdout:
            line = raw.rstrip("\n")
            self.tail.append(line)
            if self._log_out is not None:
                print(line, file=self._log_out, flush=True)

    def log_tail(self, lines: int = 40) -> str:
        """The last lines of the stack's output."""
        return "\n".join(list(self.tail)[-lines:])

    def exited(self) -> bool:
        """True once ``up`` has exited (it does when a process of the stack dies... or stops)."""
        return self._proc is None or self._proc.poll() is not None

    def pids(self) -> dict[str, int]:
        """Process name -> pid of every process ``up`` started (each leads its own group)."""
        if self._proc is None:
            return {}
        stats = all_stats()
        for child in children(self._proc.pid, stats):
            name = process_name(cmdline(child.pid))
            if name is not None:
                self._seen.setdefault(name, child.pid)
        return dict(self._seen)

    @property
    def up_pid(self) -> int | None:
        """The ``up`` process (leader of its own group)."""
        return None if self._proc is None else self._proc.pid

    def check_running(self) -> None:
        """Raise LiveStackError when ``up`` or any of its processes is gone."""
        if self.exited():
            raise LiveStackError("the stack stopped:\n" + self.log_tail())
        gone = [n for n, pid in self._seen.items() if not Path(f"/proc/{pid}").exists()]
        if gone:
            raise LiveStackError(f"{gone} exited:\n" + self.log_tail())

    def stop(self, timeout_s: float = 60.0) -> list[int]:
        """Stop the stack; kill what outlives ``timeout_s``. Returns pids that had to be killed
        after ``up`` returned (empty when ``up`` stopped everything itself)."""
        self.pids()
        self._exit.close()
        self.bus = None
        if self._proc is not None and self._proc.poll() is None:
            signal_group(self._proc.pid, signal.SIGTERM)
            try:
                self._proc.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                signal_group(self._proc.pid, signal.SIGKILL)
                self._proc.wait(timeout=10.0)
        left = self._leftovers()
        for pid in left:
            signal_group(pid, signal.SIGKILL)
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
        if self._proc is not None:
            signal_group(self._proc.pid, signal.SIGKILL)  # anything left in up's own group
        if self._pump is not None:
            self._pump.join(timeout=5.0)
        shutil.rmtree(self._tmp, ignore_errors=True)
        return left

    def _leftovers(self) -> list[int]:
        """Live processes of this stack: the groups it started, or any naming its router."""
        deadline = time.monotonic() + 5.0
        while True:
            stats = all_stats()
            groups = set(self._seen.values())
            left = [
                s.pid
                for s in stats
                if s.pid != os.getpid()
                and (s.pgid in groups or self.endpoint in " ".join(cmdline(s.pid)))
            ]
            if not left or time.monotonic() > deadline:
                return left
            time.sleep(0.2)


def health_delta(
    h0: dict[str, Health], h1: dict[str, Health], service: str, key: str
) -> float | None:
    """How much ``service``'s Health counter ``key`` (or ``handled``) grew from ``h0`` to ``h1``;
    None when either snapshot lacks it."""
    a, b = h0.get(service), h1.get(service)
    if a is None or b is None:
        return None
    if key == "handled":
        return float(b.handled - a.handled)
    if key not in a.extra or key not in b.extra:
        return None
    return b.extra[key] - a.extra[key]


def fallback_kind(reason: str) -> str:
    """``missing`` / ``late`` / ``other`` for an ``MpcDiagnostics.fallback_reason``."""
    if "no crd prediction" in reason:
        return "missing"
    if "ticks old" in reason:
        return "late"
    return "other"


def reason_key(reason: str) -> str:
    """A fallback reason without its numbers (so equal causes count together)."""
    return " ".join("#" if any(c.isdigit() for c in w) else w for w in reason.split())
