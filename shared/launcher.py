"""Start services as separate processes, prefix their output, and stop them all reliably.

Used by ``thrustwalk up``, ``thrustwalk run`` and the integration tests. Every child starts in
its own session (process group) so that stopping it also stops anything it spawned.
"""

from __future__ import annotations

import collections
import os
import random
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TextIO

from shared.parent import PARENT_ENV

#: Every child's math libraries run on the calling thread: a BLAS worker pool (OpenBLAS starts
#: one thread per further core) only competes with the stack's other processes, whose matrices
#: are far too small to gain from it. An environment that sets these itself wins.
SINGLE_THREADED_MATH = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}

#: Where each process's code lives: ``python -m MODULE``. Everything else is ``services.NAME``.
MODULES: dict[str, str] = {"dashboard": "web", "rerun": "web.rerun_bridge"}


def module_for(name: str) -> str:
    """The module that runs process ``name``."""
    return MODULES.get(name, f"services.{name}")


#: Ports handed out by this process, so that two calls never return the same one.
_ISSUED_PORTS: set[int] = set()


def _ephemeral_low() -> int:
    """The lowest port the kernel hands out for ``bind(port 0)`` (Linux; 32768 elsewhere)."""
    try:
        with open("/proc/sys/net/ipv4/ip_local_port_range", encoding="ascii") as f:
            return int(f.read().split()[0])
    except (OSError, ValueError, IndexError):
        return 32768


def free_port() -> int:
    """An unused TCP port on 127.0.0.1 that a later ``bind(port 0)`` cannot take.

    The port is chosen below the kernel's ephemeral range: a port from ``bind(port 0)`` is free
    only until the socket closes, and the Zenoh peers of the same run listen on ephemeral ports,
    so one of them could take it before the process meant to bind it starts (seen in CI as the
    rerun bridge's "address already in use").
    """
    high = _ephemeral_low()
    low = max(1024, high - 12000)
    rng = random.Random()
    for _ in range(200):
        port = rng.randrange(low, high)
        if port in _ISSUED_PORTS:
            continue
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
            try:
                s.bind(("127.0.0.1", port))
            except OSError:
                continue
        _ISSUED_PORTS.add(port)
        return port
    raise RuntimeError(f"no free TCP port on 127.0.0.1 in [{low}, {high})")


def wait_for_tcp(endpoint: str, timeout_s: float) -> None:
    """Wait until ``tcp/HOST:PORT`` accepts connections; TimeoutError otherwise."""
    host, _, port = endpoint.removeprefix("tcp/").rpartition(":")
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            with socket.create_connection((host.strip("[]"), int(port)), timeout=0.2):
                return
        except OSError:
            time.sleep(0.05)
    raise TimeoutError(f"nothing listens on {endpoint} after {timeout_s} s")


@dataclass
class Child:
    """One started process and the tail of its output."""

    name: str
    proc: subprocess.Popen[str]
    tail: collections.deque[str] = field(default_factory=lambda: collections.deque(maxlen=40))


class ProcessGroup:
    """A set of named child processes with prefixed, captured output."""

    def __init__(self, out: TextIO | None = sys.stdout, env: dict[str, str] | None = None) -> None:
        self._out = out
        self._env = {
            **SINGLE_THREADED_MATH,
            **os.environ,
            "PYTHONUNBUFFERED": "1",
            "PYTHONFAULTHANDLER": "1",  # SIGABRT (the supervisor's, for a hung one): its stacks
            PARENT_ENV: str(os.getpid()),
            **(env or {}),
        }
        self._lock = threading.Lock()
        self.children: dict[str, Child] = {}
        self._threads: list[threading.Thread] = []

    def start(self, name: str, argv: list[str]) -> Child:
        """Start ``argv`` as process ``name``."""
        proc = subprocess.Popen(
            argv,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            env=self._env,
            start_new_session=True,
        )
        child = Child(name, proc)
        self.children[name] = child
        thread = threading.Thread(target=self._pump, args=(child,), daemon=True)
        thread.start()
        self._threads.append(thread)
        return child

    def start_service(self, name: str, config_argv: list[str]) -> Child:
        """Start service ``name`` with the shared config arguments."""
        return self.start(name, [sys.executable, "-m", module_for(name), *config_argv])

    def _pump(self, child: Child) -> None:
        assert child.proc.stdout is not None
        width = max(8, *(len(n) for n in self.children))
        for raw in child.proc.stdout:
            line = raw.rstrip("\n")
            child.tail.append(line)
            if self._out is not None:
                with self._lock:
                    print(f"{child.name:>{width}} | {line}", file=self._out, flush=True)

    def exited(self) -> list[tuple[str, int]]:
        """Children that have exited, with their return codes."""
        return [
            (c.name, c.proc.returncode) for c in self.children.values() if c.proc.poll() is not None
        ]

    def wait(self, name: str, timeout_s: float | None = None) -> int:
        """Wait for child ``name`` to exit; its return code."""
        return self.children[name].proc.wait(timeout=timeout_s)

    def stop(self, timeout_s: float = 5.0) -> None:
        """SIGTERM the services, then the router, SIGKILL whatever outlives ``timeout_s``."""
        services = [c for n, c in self.children.items() if n != "router"]
        routers = [c for n, c in self.children.items() if n == "router"]
        for batch in (services, routers):
            for child in batch:
                self._signal(child, signal.SIGTERM)
            deadline = time.monotonic() + timeout_s
            for child in batch:
                try:
                    child.proc.wait(timeout=max(0.0, deadline - time.monotonic()))
                except subprocess.TimeoutExpired:
                    self._signal(child, signal.SIGKILL)
                    child.proc.wait(timeout=5.0)
        for child in self.children.values():  # anything the children left in their groups
            self._signal(child, signal.SIGKILL)
        for thread in self._threads:
            thread.join(timeout=1.0)

    @staticmethod
    def _signal(child: Child, sig: signal.Signals) -> None:
        signal_group(child.proc.pid, sig)


def signal_group(pgid: int, sig: int) -> bool:
    """Send ``sig`` to process group ``pgid`` (0: none, a check); False when none of it is left.

    Children started with ``start_new_session`` lead their own group, and signalling the group
    reaches what they started themselves (a wrapper's child, a service's helpers).
    """
    try:
        os.killpg(pgid, sig)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # it exists, owned by someone else
    return True


def wait_until(predicate: Callable[[], bool], timeout_s: float, period_s: float = 0.05) -> bool:
    """Poll ``predicate`` until true or ``timeout_s`` passed."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(period_s)
    return predicate()
