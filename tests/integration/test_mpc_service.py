"""The mpc service as a real process on a real router, and in closed loop with the sim.

Each test uses its own robot name, so tests sharing the module's router never see each other.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator
from typing import TypeVar

import msgspec
import pytest

from shared.bus import Bus
from shared.config import load_stack
from shared.config.robot import load_robot_params
from shared.config.zenoh import ZenohConfig
from shared.launcher import ProcessGroup, wait_until
from shared.messages import (
    CrdPrediction,
    Health,
    ModeCommand,
    MpcDiagnostics,
    Msg,
    RobotState,
    ThrustCommand,
)
from shared.topics import (
    CMD_THRUST,
    CONTROL_MODE,
    CRD_PREDICTION,
    HEALTH,
    MPC_DIAGNOSTICS,
    STATE_MPC,
)
from thrustwalk.benchmarks.sample import sample_state
from thrustwalk.episode import EpisodeSpec, run_episode

pytestmark = pytest.mark.integration
M = TypeVar("M", bound=Msg)
PUSH = "scenario.pushes=[{start_s: 1.0, duration_s: 0.5, force_n: [0, 15, 0]}]"


def stand_state(tick: int, roll: float) -> RobotState:
    cfg = load_stack()
    q = load_robot_params(cfg.path(cfg.robot_model)).stand.joint_angles_rad
    return msgspec.structs.replace(sample_state(tick), base_rpy_rad=(roll, 0.0, 0.0),
                                   joint_pos_rad=q)  # fmt: skip


class Inbox:
    """Every ThrustCommand, MpcDiagnostics and mpc Health on ``bus``."""

    def __init__(self, bus: Bus) -> None:
        self.lock = threading.Lock()
        self.thrust: list[ThrustCommand] = []
        self.diag: list[MpcDiagnostics] = []
        self.health: list[Health] = []
        bus.subscribe(CMD_THRUST, self._add(self.thrust))
        bus.subscribe(MPC_DIAGNOSTICS, self._add(self.diag))
        bus.subscribe(HEALTH, self._add(self.health), service="mpc")

    def _add(self, out: list[M]) -> Callable[[M], None]:
        def add(msg: M) -> None:
            with self.lock:
                out.append(msg)

        return add

    def ticks(self) -> list[int]:
        with self.lock:
            return [t.tick for t in self.thrust]


@pytest.fixture
def mpc_bus(router_endpoint: str, request: pytest.FixtureRequest) -> Iterator[Bus]:
    robot = request.node.name[:30]
    group = ProcessGroup(out=None)
    with Bus.open(ZenohConfig(router_endpoint=router_endpoint), robot) as bus:
        group.start_service(
            "mpc",
            ["--set", f"zenoh.router_endpoint={router_endpoint}", "--set", f"robot={robot}",
             "--set", "mpc.mode=crd",
             # far above any scheduling delay: the test is about waiting, expiry is unit-tested
             # (tests/unit/services/mpc/test_loop.py); at 2 s a loaded machine expired state(0) twice
             "--set", "mpc.crd.lockstep_wait_s=60.0"],
        )  # fmt: skip
        try:
            assert wait_until(lambda: "mpc" in bus.alive_services(0.3), 60.0)
            yield bus
        finally:
            group.stop()


def test_service_answers_states_and_waits_for_crd_in_lockstep(mpc_bus: Bus) -> None:
    inbox = Inbox(mpc_bus)
    state_pub = mpc_bus.state_publisher(5)
    crd_pub = mpc_bus.publisher(CRD_PREDICTION)
    mode_pub = mpc_bus.publisher(CONTROL_MODE)
    # crd mode, lockstep: state(0) alone is not answered (sent repeatedly, as the plant resends
    # while it waits, which also covers discovery); crd(0) releases it
    for _ in range(10):
        state_pub.put(stand_state(0, -0.05))
        time.sleep(0.05)
    assert inbox.ticks() == []
    crd_pub.put(CrdPrediction(tick=0, force_body_n=(0.0, 0.0, 16.0) * 4, contact_prob=(1.0,) * 4,
                              residual_ang_acc_rad_s2=(-3.0, 0.0, 0.0), model_id="t",
                              infer_us=1.0))  # fmt: skip
    assert wait_until(lambda: inbox.ticks() == [0], 10.0), inbox.ticks()
    with inbox.lock:
        diag = inbox.diag[-1]
    assert diag.mode_used == "crd" and diag.residual_ang_acc_rad_s2 == (-3.0, 0.0, 0.0)
    # nominal: answered at once, once per due tick (tick 3 is not due)
    mode_pub.put(ModeCommand(mode="nominal"))

    def answered_5() -> bool:
        state_pub.put(stand_state(5, -0.05))
        return 5 in inbox.ticks()

    assert wait_until(answered_5, 10.0)
    mpc_bus.publisher(STATE_MPC).put(stand_state(3, -0.05))  # on the key, not due: ignored
    assert wait_until(
        lambda: any(h.extra.get("solve_us_p50", 0.0) > 0.0 for h in list(inbox.health)), 10.0
    )
    assert 3 not in inbox.ticks()
    with inbox.lock:
        last = [d for d in inbox.diag if d.tick == 5][-1]
        thrust = [t for t in inbox.thrust if t.tick == 5][-1]
    assert last.mode_used == "nominal" and last.status.startswith("solved")
    assert max(thrust.thrust_n) > 0.0


@pytest.mark.slow
def test_closed_loop_thrust_keeps_a_pushed_robot_up() -> None:
    """Sim + mpc in lockstep, standing, pushed 15 N along +y: no thrust falls; MPC does not."""
    common = ("services=[mpc]", PUSH)
    spec_none = EpisodeSpec(scenario="stand", controller="none", duration_s=3.0,
                            overrides=("services=[]", PUSH))  # fmt: skip
    spec_mpc = EpisodeSpec(scenario="stand", controller="nominal", duration_s=3.0,
                           overrides=common)  # fmt: skip
    none = run_episode(spec_none).metrics
    mpc = run_episode(spec_mpc).metrics
    assert none["fell"], none  # the push is large enough to matter
    assert not mpc["fell"] and mpc["max_abs_roll_deg"] < 5.0, mpc
