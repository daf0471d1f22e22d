"""Run docker-compose.yml as a topology of real processes, one network namespace per container.

What a container engine would do with the file, done with Linux namespaces and no engine:

* every service gets its own network namespace (its own loopback: ``127.0.0.1`` in one service
  is not another's) on one bridge, the compose network, with an address of its own;
* every service gets its own mount namespace in which a private hosts file is bind-mounted over
  ``/etc/hosts`` (each service name resolves to its address, as the engine's DNS answers); the
  image's ``WORKDIR`` is this checkout under an overlay whose upper layer is the run's (what a
  container writes stays there), and the file's ``volumes`` are bind-mounted (``:ro`` read-only)
  at their place under it; a writable volume's host side is a fresh directory of the run, so a
  run writes nothing into the checkout;
* each service runs its ``entrypoint`` + ``command`` as written, found on ``PATH`` (the
  ``thrustwalk`` console script beside ``sys.executable``), with exactly its ``environment`` from
  the file and the Dockerfile's ``ENV``, plus what running outside the image needs: ``PATH``,
  ``PYTHONPATH`` (this checkout) and the launcher's PID so that a killed test leaves no orphans;
* services start in ``depends_on`` order, waiting for ``condition: service_healthy``; each
  healthcheck ``test`` runs as written, in its service's namespaces and environment, within the
  file's ``timeout``, every second until it passes or ``start_period + retries * interval`` ends;
* a second machine, one more namespace on the bridge, configured as a Zenoh client of the router
  by name, sees every service handle data (``thrustwalk status --json``: healthchecks only see a
  service alive), subscribes to the robot's state and pushes the robot with ``thrustwalk push``;
* ``docker-compose down``: SIGTERM in reverse start order, SIGKILL after the grace period, and
  each service must have exited 0.

Nothing here touches a system file: the namespaces are held by processes of the run
(``unshare``), entered with ``nsenter``, and vanish with them. Needs root (CI runs as root).

A service that exits before the run ends fails it: the file's ``restart`` policy would hide a
deterministic failure behind a restart loop, and a healthy topology needs no restart. Not
emulated: the image's own Python and packages (the venv's are used) and its ``USER`` (the
processes run as the test's user).
"""

from __future__ import annotations

import json
import os
import shlex
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import yaml

from shared.parent import PARENT_ENV
from tests.integration.compose_file import (
    Service,
    TopologyError,
    load_image,
    load_services,
    overrides,
    start_order,
)
from tests.integration.netns import ROOT, Host, Network, kill_group, run_in

PUSH_FORCE_N = (0.0, 15.0, 0.0)  # the paper's test push
PUSH_DURATION_S = 1.0
REMOTE = "remote"  # the second machine's host name


# -- processes -------------------------------------------------------------------------------


@dataclass
class Running:
    """A started service process and where its output goes."""

    service: Service
    host: Host
    proc: subprocess.Popen[bytes]
    log: Path
    started: float = field(default_factory=time.monotonic)
    healthy: bool = False

    def tail(self, lines: int = 30) -> str:
        """The last lines of its output."""
        text = self.log.read_text(errors="replace").splitlines()
        return "\n".join(f"  {self.service.name} | {t}" for t in text[-lines:])


def _outside_image_env() -> dict[str, str]:
    """What running outside the image needs: the console scripts, this checkout, the launcher."""
    bin_dir = str(Path(sys.executable).parent)
    return {
        "PATH": f"{bin_dir}:/usr/local/bin:/usr/bin:/bin:/usr/sbin:/sbin",
        "PYTHONPATH": str(ROOT),
        PARENT_ENV: str(os.getpid()),
    }


@dataclass
class Report:
    """What one run saw."""

    healthy: list[str]  # in the order they passed their healthchecks
    push_answer: str  # what ``thrustwalk push`` printed
    states_seen: int  # states the second machine received
    states_pushed: int  # of them, with the push force applied
    working: dict[str, dict[str, Any]]  # ``thrustwalk status --json`` rows once all worked
    exit_codes: dict[str, int | None]  # after SIGTERM, None: killed after the grace period


class Topology:
    """The started topology of one compose file; :func:`run_compose` drives it."""

    def __init__(
        self, compose_file: Path, workdir: Path, dockerfile: Path, project_dir: Path
    ) -> None:
        self.compose_file = compose_file
        self.project_dir = project_dir
        workdir.mkdir(parents=True, exist_ok=True)
        self.workdir = workdir
        self.image = load_image(dockerfile)
        if not self.image.editable:  # this run's code is the checkout, the image's would not be
            raise TopologyError(
                f"{dockerfile} does not install the project editable: its code would run from "
                "site-packages, where it finds no configs/ or models/ beside it"
            )
        self.services = start_order(load_services(yaml.safe_load(compose_file.read_text())))
        self.network = Network(workdir, [s.name for s in self.services] + [REMOTE])
        self.running: dict[str, Running] = {}
        self.healthy: list[str] = []

    # where the image's paths are here
    def container_path(self, path: str) -> Path:
        """A path in the container as a path here: the image's WORKDIR is this checkout."""
        rel = os.path.relpath(path, self.image.workdir)
        if rel.startswith(".."):
            raise TopologyError(f"{path} is outside the image's WORKDIR {self.image.workdir}")
        return ROOT / rel

    def container_setup(self, svc: Service) -> list[str]:
        """Shell lines that make the container's filesystem in its mount namespace.

        The image is this checkout under an overlay whose upper layer is the run's own (what the
        container writes stays there), with the volumes bind-mounted at their places (``:ro``
        read-only). A volume's host side is the project's directory for a read-only volume and a
        fresh directory of the run for a writable one, so a run writes nothing into the checkout.
        """
        layer = self.workdir / "containers" / svc.name
        for sub in ("upper", "work"):
            (layer / sub).mkdir(parents=True)
        q = shlex.quote
        staged, lines = [], []
        for i, vol in enumerate(svc.volumes):
            if vol.read_only:
                source = (self.project_dir / vol.host).resolve()
            else:
                source = layer / "volumes" / str(i)
                source.mkdir(parents=True)
            if not source.is_dir():
                raise TopologyError(f"{svc.name}: volume source {vol.host} is not a directory")
            stage = layer / f"stage{i}"  # the host side, held before the overlay hides it
            stage.mkdir()
            lines.append(f"mount --bind {q(str(source))} {q(str(stage))}")
            staged.append((stage, self.container_path(vol.container), vol.read_only))
        lines.append(
            f"mount -t overlay overlay -o lowerdir={q(str(ROOT))},upperdir={q(str(layer / 'upper'))}"
            f",workdir={q(str(layer / 'work'))} {q(str(ROOT))}"
        )
        for stage, target, read_only in staged:
            lines += [
                f"mkdir -p {q(str(target))}",
                f"mount --bind {q(str(stage))} {q(str(target))}",
            ]
            if read_only:
                lines.append(f"mount -o remount,bind,ro {q(str(target))}")
        return lines

    def env(self, svc: Service) -> dict[str, str]:
        """The container's environment: the image's ENV, the file's, what the outside needs."""
        return {**self.image.env, **svc.environment, **_outside_image_env()}

    def start(self, svc: Service) -> Running:
        """Start ``svc``'s entrypoint + command in a host of its own."""
        for dep, condition in svc.depends_on.items():
            if condition == "service_healthy":
                self.wait_healthy(self.running[dep])
            elif condition != "service_started":
                raise TopologyError(f"{svc.name}: depends_on condition {condition} not emulated")
        host = self.network.add(svc.name, self.container_setup(svc))
        log = self.workdir / f"{svc.name}.log"
        with log.open("wb") as out:
            proc = subprocess.Popen(
                host.enter(svc.argv),
                env=self.env(svc),
                stdin=subprocess.DEVNULL,
                stdout=out,
                stderr=subprocess.STDOUT,
                start_new_session=True,
            )
        run = Running(svc, host, proc, log)
        self.running[svc.name] = run
        return run

    def check_alive(self) -> None:
        """Fail on the first service that exited."""
        for run in self.running.values():
            code = run.proc.poll()
            if code is not None:
                raise TopologyError(
                    f"service {run.service.name} ({shlex.join(run.service.argv)}) exited with "
                    f"{code} on {run.host.name}:\n{run.tail()}"
                )

    def wait_healthy(self, run: Running) -> None:
        """Run the healthcheck as written until it passes; fail at the engine's deadline."""
        svc = run.service
        if run.healthy or svc.health_argv is None:
            return
        deadline = run.started + svc.health_deadline_s
        while True:  # every second, not every interval: the interval is a cadence, not a rule
            self.check_alive()
            code, out = run_in(run.host, svc.health_argv, self.env(svc), svc.health_timeout_s)
            if code == 0:
                run.healthy = True
                self.healthy.append(svc.name)
                return
            last = f"exit {code}" if code is not None else f"timed out ({svc.health_timeout_s} s)"
            last += ":\n" + out.strip()
            if time.monotonic() > deadline:
                self.check_alive()
                raise TopologyError(
                    f"service {svc.name} is not healthy {svc.health_deadline_s:g} s after its "
                    f"start: {shlex.join(svc.health_argv)} -> {last}\n{run.tail()}"
                )
            time.sleep(1.0)

    def stop(self) -> dict[str, int | None]:
        """SIGTERM in reverse start order, SIGKILL after the grace period; the exit codes."""
        codes: dict[str, int | None] = {}
        for run in reversed(self.running.values()):
            kill_group(run.proc, signal.SIGTERM)
            try:
                codes[run.service.name] = run.proc.wait(run.service.stop_grace_s)
            except subprocess.TimeoutExpired:
                codes[run.service.name] = None
            kill_group(run.proc, signal.SIGKILL)
            if run.proc.poll() is None:
                run.proc.wait(5.0)
        return codes

    def close(self) -> None:
        """Stop whatever still runs and let the namespaces go."""
        for run in self.running.values():
            kill_group(run.proc, signal.SIGKILL)
            if run.proc.poll() is None:
                run.proc.wait(5.0)
        self.network.close()

    # the second machine
    def router_endpoint(self) -> str:
        """``tcp/NAME:PORT`` of the router service, as another machine on the network dials it."""
        for svc in self.services:
            if svc.argv[-1:] == ("router",):
                listen = overrides(svc.environment).get("zenoh.router_endpoint", "")
                port = listen.rpartition(":")[2]
                if not port.isdigit():
                    raise TopologyError(f"router {svc.name} listens on no port: {listen!r}")
                return f"tcp/{svc.name}:{port}"
        raise TopologyError("no service runs the router")

    def remote(self) -> Host:
        """The second machine: a host on the network with this checkout (no container)."""
        host = self.network.hosts.get(REMOTE)
        return host if host is not None else self.network.add(REMOTE, [])

    def remote_args(self) -> list[str]:
        """How the second machine joins: a Zenoh client of the router, by the router's name."""
        return ["--set", "zenoh.mode=client",
                "--set", f"zenoh.router_endpoint={self.router_endpoint()}"]  # fmt: skip

    def remote_status(self) -> dict[str, dict[str, Any]]:
        """``thrustwalk status --json`` on the second machine: every service's Health."""
        argv = ["thrustwalk", "status", "--json", "--window", "2.5", *self.remote_args()]
        code, out = run_in(self.remote(), argv, {**self.image.env, **_outside_image_env()}, 30.0)
        try:
            table: dict[str, dict[str, Any]] = json.loads(out[out.index("{") :])["services"]
        except (ValueError, KeyError) as err:
            raise TopologyError(f"{shlex.join(argv)} -> exit {code}, {err}:\n{out}") from None
        return table

    def wait_working(self, timeout_s: float = 30.0) -> dict[str, dict[str, Any]]:
        """Wait until, seen from the second machine, every service with a Health handles data.

        Alive is not enough: services that cannot reach each other are alive, healthy by their
        healthchecks, and idle. A service works when it handles messages (``loop_hz > 0``) or,
        a renderer without viewers, has seen the plant's newest tick (``state_tick``).
        """
        deadline = time.monotonic() + timeout_s
        while True:
            self.check_alive()
            table = self.remote_status()
            idle = {
                name: row
                for name, row in table.items()
                if name in self.running
                and (
                    not row["alive"]
                    or (
                        row["status"] is not None
                        and not row["loop_hz"]
                        and row.get("extra", {}).get("state_tick", -1) < 0
                    )
                )
            }
            missing = sorted(set(self.running) - set(table))
            if not idle and not missing:
                return table
            if time.monotonic() > deadline:
                rows = "\n".join(f"  {n}: {json.dumps(r)}" for n, r in sorted(idle.items()))
                raise TopologyError(
                    f"services alive but not working {timeout_s:g} s after all were healthy "
                    f"(missing from status: {missing}):\n{rows}"
                )

    def push_from_remote(self) -> tuple[str, int, int]:
        """Push from the second machine; (answer, states seen, states with the push force)."""
        remote = self.remote()
        zenoh_args = self.remote_args()
        env = {**self.image.env, **_outside_image_env()}
        states = self.workdir / "remote-states.jsonl"
        echo_argv = ["thrustwalk", "echo", "state", "--json", "--rate", "50",
                     "--duration", "120", *zenoh_args]  # fmt: skip
        with states.open("wb") as out:
            echo = subprocess.Popen(
                remote.enter(echo_argv),
                env=env,
                stdin=subprocess.DEVNULL,
                stdout=out,
                stderr=subprocess.STDOUT,
                start_new_session=True,
            )
        try:
            seen = _poll(lambda: self._states(states)[0] > 0 or echo.poll() is not None, 30.0)
            self.check_alive()
            if not seen or echo.poll() is not None:
                raise TopologyError(
                    f"the second machine receives no state: {shlex.join(echo_argv)}:\n"
                    + states.read_text(errors="replace")[-2000:]
                )
            fx, fy, fz = PUSH_FORCE_N
            push_argv = ["thrustwalk", "push", "--force", f"{fx:g},{fy:g},{fz:g}",
                         "--duration", f"{PUSH_DURATION_S:g}", *zenoh_args]  # fmt: skip
            code, answer = run_in(remote, push_argv, env, 20.0)
            if code != 0 or "accepted" not in answer:
                raise TopologyError(f"{shlex.join(push_argv)} -> exit {code}:\n{answer}")
            _poll(lambda: self._states(states)[1] > 0, 10.0)
            total, pushed = self._states(states)
            if pushed == 0:
                raise TopologyError(
                    f"the push was accepted ({answer.strip()}) but none of the {total} states "
                    f"received carries push_force_world_n={list(PUSH_FORCE_N)}"
                )
            return answer.strip(), total, pushed
        finally:
            kill_group(echo, signal.SIGTERM)
            try:
                echo.wait(5.0)
            except subprocess.TimeoutExpired:
                kill_group(echo, signal.SIGKILL)
                echo.wait(5.0)

    @staticmethod
    def _states(path: Path) -> tuple[int, int]:
        total = pushed = 0
        for line in path.read_text(errors="replace").splitlines():
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                continue
            if not isinstance(row, dict) or row.get("type") != "RobotState":
                continue
            total += 1
            if tuple(row["msg"]["push_force_world_n"]) == PUSH_FORCE_N:
                pushed += 1
        return total, pushed


def _poll(predicate: Callable[[], bool], timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.2)
    return predicate()


@contextmanager
def started(
    compose_file: Path, workdir: Path, dockerfile: Path, project_dir: Path
) -> Iterator[Topology]:
    """The topology, torn down (processes, then namespaces) however the block ends."""
    topo = Topology(compose_file, workdir, dockerfile, project_dir)
    try:
        yield topo
    finally:
        topo.close()


def run_compose(
    compose_file: Path,
    workdir: Path,
    *,
    project_dir: Path | None = None,
    dockerfile: Path = ROOT / "Dockerfile",
    log: IO[str] | None = None,
) -> Report:
    """Start every service, wait until each is healthy, push from a second machine, stop.

    ``project_dir`` (default: the file's directory) is where the volumes' host paths start.
    Raises :class:`TopologyError` at the first thing that does not work as the file says.
    """
    project = compose_file.parent if project_dir is None else project_dir
    with started(compose_file, workdir, dockerfile, project) as topo:
        for svc in topo.services:
            topo.start(svc)
            topo.check_alive()
        for run in topo.running.values():
            topo.wait_healthy(run)
        if log is not None:
            print(f"healthy: {', '.join(topo.healthy)}", file=log)
        working = topo.wait_working()
        if log is not None:
            print(f"working: {json.dumps(working)}", file=log)
        answer, total, pushed = topo.push_from_remote()
        topo.check_alive()
        codes = topo.stop()
        report = Report(topo.healthy, answer, total, pushed, working, codes)
    unclean = {n: c for n, c in report.exit_codes.items() if c != 0}
    if unclean:
        logs = "\n".join(
            (workdir / f"{n}.log").read_text(errors="replace")[-1500:] for n in unclean
        )
        raise TopologyError(f"services did not stop cleanly on SIGTERM: {unclean}\n{logs}")
    return report


def require_tools() -> None:
    """Fail (not skip) when the namespace tools or root are missing."""
    missing = [t for t in ("unshare", "nsenter", "ip", "mount") if shutil.which(t) is None]
    if missing:
        raise TopologyError(f"missing {missing}: util-linux and iproute2 run the topology")
    if os.geteuid() != 0:
        raise TopologyError("the compose topology needs root for its namespaces")
