"""The stack config: one frozen struct nesting every service's section (configs/stack.yaml)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal

import msgspec

from shared.config.base import Config
from shared.config.crd import CrdConfig
from shared.config.dashboard import DashboardConfig
from shared.config.gait import GaitConfig
from shared.config.hardware import HardwareConfig
from shared.config.loader import load
from shared.config.mpc import MpcConfig
from shared.config.recorder import RecorderConfig
from shared.config.scenario import ScenarioConfig
from shared.config.scheduling import SchedulingConfig
from shared.config.sim import SimConfig
from shared.config.zenoh import ZenohConfig

CONFIGS_DIR = Path(__file__).resolve().parents[2] / "configs"


class RatesConfig(Config, frozen=True, kw_only=True):
    """Loop rates. Physics and MPC rates must divide into whole control ticks."""

    physics_hz: int = 1000
    control_hz: int = 500
    mpc_hz: int = 100

    def __post_init__(self) -> None:
        if self.physics_hz % self.control_hz or self.control_hz % self.mpc_hz:
            raise ValueError(
                "rates: physics_hz must be a multiple of control_hz, and control_hz of mpc_hz"
            )

    @property
    def physics_per_control(self) -> int:
        """Physics steps per control tick."""
        return self.physics_hz // self.control_hz

    @property
    def control_per_mpc(self) -> int:
        """Control ticks per MPC solve."""
        return self.control_hz // self.mpc_hz

    @property
    def control_dt_s(self) -> float:
        """Control period."""
        return 1.0 / self.control_hz


class LockstepConfig(Config, frozen=True, kw_only=True):
    """The plant's clock: lockstep (wait for due commands) or realtime (wall clock)."""

    enabled: bool = True
    reply_timeout_s: float = 10.0
    startup_timeout_s: float = 120.0  # imports under load (torch, pinocchio) can take a minute
    resend_after_s: float = 0.5  # republish state(k) while waiting, covers discovery races
    # Non-service processes the plant also waits for (their liveliness), e.g. the episode
    # runner's state listener, so that nobody misses tick 0.
    observers: tuple[str, ...] = ()


class SupervisorConfig(Config, frozen=True, kw_only=True):
    """How ``thrustwalk up`` treats a process that exits or hangs: restart it, with backoff, up to
    a limit."""

    restart: bool = True
    max_restarts: int = 5  # per process within window_s; then it stays down (status: fault)
    window_s: float = 60.0  # [s] restarts older than this no longer count
    backoff_initial_s: float = 0.5  # [s] wait before the first restart
    backoff_max_s: float = 8.0  # [s] the wait doubles per restart within the window, up to this
    # A process that runs but reports no Health (2 Hz) is hung and is killed, then restarted as
    # an exit: none within start_timeout_s of its start, or none for silent_timeout_s since its
    # last report. 0 turns the check off.
    start_timeout_s: float = 30.0  # [s] covers the slowest start (imports, model loads)
    silent_timeout_s: float = 10.0  # [s]

    def __post_init__(self) -> None:
        if self.max_restarts < 0 or self.window_s <= 0 or self.backoff_initial_s < 0:
            raise ValueError("supervisor: max_restarts >= 0, window_s > 0, backoff_initial_s >= 0")
        if self.backoff_max_s < self.backoff_initial_s:
            raise ValueError("supervisor: backoff_max_s must be >= backoff_initial_s")
        if self.start_timeout_s < 0 or self.silent_timeout_s < 0:
            raise ValueError("supervisor: start_timeout_s and silent_timeout_s >= 0 (0: off)")


class StackConfig(Config, frozen=True, kw_only=True):
    """Everything one stack (one robot name) needs; every process loads the same one."""

    # one chunk of every key (shared.topics): no '/', no key-expression wildcards or specials
    robot: Annotated[str, msgspec.Meta(pattern=r"^[^/*$#?\s]{1,64}$")] = "husky"
    plant: Literal["sim", "hardware"] = "sim"
    services: tuple[str, ...] = ("gait", "mpc")  # started after the plant, in this order
    rates: RatesConfig = RatesConfig()
    lockstep: LockstepConfig = LockstepConfig()
    supervisor: SupervisorConfig = SupervisorConfig()
    scheduling: SchedulingConfig = SchedulingConfig()
    zenoh: ZenohConfig = ZenohConfig()
    robot_model: str = "robot/husky_beta.yaml"  # relative to configs_dir
    sim: SimConfig = SimConfig()
    hardware: HardwareConfig = HardwareConfig()
    gait: GaitConfig = GaitConfig()
    mpc: MpcConfig = MpcConfig()
    crd: CrdConfig = CrdConfig()
    recorder: RecorderConfig = RecorderConfig()
    dashboard: DashboardConfig = DashboardConfig()
    scenario: ScenarioConfig = ScenarioConfig()
    configs_dir: str = str(CONFIGS_DIR)

    @property
    def processes(self) -> tuple[str, ...]:
        """Every process of the stack besides the router: the plant first, then ``services``."""
        return (self.plant, *self.services)

    def path(self, relative: str) -> Path:
        """A path relative to the configs directory."""
        return Path(self.configs_dir) / relative


def load_stack(
    overrides: list[str] | tuple[str, ...] = (),
    *,
    configs_dir: Path = CONFIGS_DIR,
    stack_file: str = "stack.yaml",
    scenario: str | None = None,
) -> StackConfig:
    """Load ``configs_dir/stack_file`` with its includes, a scenario by name, and overrides."""
    extra: dict[str, Any] = {"configs_dir": str(configs_dir)}
    if scenario is not None:
        extra["scenario"] = f"scenarios/{scenario}.yaml"
    return load(StackConfig, configs_dir, stack_file, overrides, extra)
