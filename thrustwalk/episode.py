"""Run one headless lockstep episode of the real distributed stack, and measure it.

Every service is its own process on a private router (a free loopback port), so episodes can
run in parallel without sharing a network. The controllers start first and announce
liveliness; then the plant starts, waits for them, runs ``scenario.duration_s`` in lockstep and
exits. This process listens to the state stream and turns it into ``thrustwalk.metrics``.
"""

from __future__ import annotations

import importlib.util
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import msgspec

from shared.bus import Bus
from shared.config import CONFIGS_DIR, StackConfig, load_stack
from shared.config.robot import load_robot_params
from shared.config.zenoh import ONE_PROCESS_ZID
from shared.launcher import ProcessGroup, free_port, wait_for_tcp
from shared.mcap_read import is_complete
from shared.messages import RobotState
from shared.topics import STATE
from thrustwalk.metrics import EpisodeMetrics, Trace

Controller = Literal["none", "nominal", "crd"]
#: The services each controller needs besides the plant (in start order).
CONTROLLER_SERVICES: dict[str, tuple[str, ...]] = {
    "none": ("gait",),
    "nominal": ("gait", "mpc"),
    "crd": ("gait", "crd", "mpc"),
}


#: The liveliness name of the runner's state listener; the plant waits for it (no missed ticks).
OBSERVER = "episode"
#: How long stopped services get before SIGKILL. The recorder drains its queue and finishes the
#: file on SIGTERM; a `collect` episode on a loaded 2-core machine was reported done with its
#: MCAP cut before the footer, most likely a recorder killed at the launcher's default 5 s.
STOP_TIMEOUT_S = 30.0


class EpisodeError(RuntimeError):
    """The episode could not run to its end; the message says which process and why."""


@dataclass(frozen=True)
class EpisodeSpec:
    """What to run: a scenario, a controller, a seed, and config overrides."""

    scenario: str
    controller: Controller = "nominal"
    seed: int = 0
    duration_s: float | None = None
    overrides: tuple[str, ...] = ()
    record: Path | None = None
    configs_dir: Path = CONFIGS_DIR

    def config_argv(self, router_endpoint: str) -> list[str]:
        """The config arguments every process of this episode gets."""
        services = list(CONTROLLER_SERVICES[self.controller])
        sets = [
            "lockstep.enabled=true",
            f"lockstep.observers=[{OBSERVER}]",
            f"zenoh.router_endpoint={router_endpoint}",
            f"sim.seed={self.seed}",
            f"mpc.mode={self.controller}",
        ]
        if self.duration_s is not None:
            sets.append(f"scenario.duration_s={self.duration_s}")
        if self.record is not None:
            services.append("recorder")
            sets.append(f"recorder.path={self.record}")
        sets.append(f"services=[{','.join(services)}]")
        argv = ["--configs", str(self.configs_dir), "--scenario", self.scenario]
        for text in (*sets, *self.overrides):
            argv += ["--set", text]
        return argv

    def load(self) -> StackConfig:
        """The resolved config (validates before anything starts)."""
        argv = self.config_argv("tcp/127.0.0.1:7447")
        overrides = [argv[i + 1] for i, a in enumerate(argv) if a == "--set"]
        return load_stack(overrides, configs_dir=self.configs_dir, scenario=self.scenario)


@dataclass
class EpisodeResult:
    """Metrics (the ``run --json`` object) and, when asked, the trace for plots."""

    metrics: dict[str, Any]
    trace: Trace | None = None
    config: StackConfig | None = field(default=None, repr=False)


def missing_services(controller: Controller) -> list[str]:
    """Services this controller needs that are not installed in this checkout."""
    return [
        s
        for s in CONTROLLER_SERVICES[controller]
        if importlib.util.find_spec(f"services.{s}") is None
    ]


def run_episode(
    spec: EpisodeSpec, *, keep_trace: bool = False, log_out: Any = None, min_rtf: float = 0.05
) -> EpisodeResult:
    """Run ``spec`` to its end and return its metrics; raise EpisodeError on any failure."""
    missing = missing_services(spec.controller)
    if missing:
        raise EpisodeError(f"controller {spec.controller!r} needs {missing}, not built yet")
    cfg = spec.load()
    if cfg.zenoh.zid:
        raise EpisodeError(ONE_PROCESS_ZID)
    stand_m = load_robot_params(cfg.path(cfg.robot_model)).stand.base_height_m
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    argv = spec.config_argv(endpoint)
    metrics = EpisodeMetrics(stand_m, keep_trace=keep_trace)
    lock = threading.Lock()
    group = ProcessGroup(out=log_out)
    t0 = time.monotonic()
    try:
        group.start_service("router", argv)
        wait_for_tcp(endpoint, 30.0)
        with Bus.open(
            msgspec.structs.replace(cfg.zenoh, router_endpoint=endpoint), cfg.robot
        ) as bus:

            def on_state(s: RobotState) -> None:
                with lock:
                    metrics.add(s)

            bus.subscribe(STATE, on_state)
            bus.declare_alive(OBSERVER)
            for name in cfg.services:
                group.start_service(name, argv)
            not_alive = bus.wait_alive(
                set(cfg.services),
                cfg.lockstep.startup_timeout_s,
                abort=lambda: bool(group.exited()),
            )
            _raise_if_exited(group)
            if not_alive:
                raise EpisodeError(f"not alive in time: {', '.join(sorted(not_alive))}")
            t_start = time.monotonic()
            group.start_service(cfg.plant, argv)
            budget_s = cfg.scenario.duration_s / min_rtf + cfg.lockstep.startup_timeout_s
            deadline = time.monotonic() + budget_s
            while group.children[cfg.plant].proc.poll() is None:
                _raise_if_exited(group, except_=cfg.plant)
                if time.monotonic() > deadline:
                    raise EpisodeError(f"{cfg.plant} still running after {budget_s:.0f} s")
                time.sleep(0.05)
            rc = group.children[cfg.plant].proc.returncode
            if rc != 0:
                tail = "\n".join(group.children[cfg.plant].tail)
                raise EpisodeError(f"{cfg.plant} exited with code {rc}:\n{tail}")
            wall_s = time.monotonic() - t_start
            time.sleep(0.2)  # the last states in flight
    finally:
        group.stop(timeout_s=STOP_TIMEOUT_S)
    if spec.record is not None:
        _check_recording(group, spec.record)
    expected_ticks = round(cfg.scenario.duration_s * cfg.rates.control_hz) + 1
    with lock:
        if metrics.ticks != expected_ticks:
            raise EpisodeError(
                f"the state listener saw {metrics.ticks} of {expected_ticks} ticks: metrics invalid"
            )
        out: dict[str, Any] = {
            "scenario": spec.scenario,
            "controller": spec.controller,
            "seed": spec.seed,
            "duration_s": cfg.scenario.duration_s,
            **metrics.summary(),
            "wall_s": round(wall_s, 3),
            "rtf": round(metrics.t_s / wall_s, 3) if wall_s > 0 else 0.0,
            "total_wall_s": round(time.monotonic() - t0, 3),
        }
    return EpisodeResult(out, metrics.trace, cfg)


def _raise_if_exited(group: ProcessGroup, except_: str | None = None) -> None:
    for name, rc in group.exited():
        if name != except_:
            tail = "\n".join(group.children[name].tail)
            raise EpisodeError(f"{name} exited early with code {rc}:\n{tail}")


def _check_recording(group: ProcessGroup, path: Path) -> None:
    """Raise EpisodeError unless the recorder exited cleanly and left a finished file."""
    rc = group.children["recorder"].proc.returncode
    if rc != 0 or not is_complete(path):
        tail = "\n".join(group.children["recorder"].tail)
        raise EpisodeError(f"recording {path} is incomplete (recorder exit code {rc}):\n{tail}")
