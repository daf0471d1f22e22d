"""A forced fall on the real stack: the wall-clock sim and the gait as processes on a real
router, the legs alone (``mpc.mode=none``), a 60 N sideways push for 0.5 s. The plant declares
the fall: Health ``fault`` with the reason, every state from then on reports the stop with
thrust 0, the gait's commands are refused (counted), nothing moves; a reset clears it."""

from __future__ import annotations

import threading
import time

import msgspec
import numpy as np
import pytest

from shared.bus import Bus
from shared.config.zenoh import ZenohConfig
from shared.launcher import ProcessGroup, wait_until
from shared.messages import Health, Push, ResetRequest, RobotState
from shared.topics import HEALTH, PUSH_REQUEST, RESET, STATE

pytestmark = pytest.mark.integration


def test_a_60n_push_with_the_legs_alone_faults_the_plant_until_reset(
    router_endpoint: str,
) -> None:
    robot = "fallproc"
    sets = [f"zenoh.router_endpoint={router_endpoint}", f"robot={robot}", "mpc.mode=none"]
    sets += ["lockstep.enabled=false", "sim.settle_s=0.5", "services=[gait]"]
    argv = [a for s in sets for a in ("--set", s)]
    group = ProcessGroup(out=None)
    children = [group.start_service("sim", argv), group.start_service("gait", argv)]
    lock = threading.Lock()
    states: list[RobotState] = []
    health: list[Health] = []
    dstate, dhealth = msgspec.json.Decoder(RobotState).decode, msgspec.json.Decoder(Health).decode

    def on_state(_k: str, payload: bytes) -> None:
        with lock:
            states.append(dstate(payload))

    def on_health(_k: str, payload: bytes) -> None:
        with lock:
            health.append(dhealth(payload))

    def logs() -> str:
        return "\n".join(line for c in children for line in c.tail)

    def last_health() -> Health | None:
        with lock:
            return health[-1] if health else None

    try:
        with Bus.open(ZenohConfig(router_endpoint=router_endpoint), robot) as bus:
            bus.subscribe_raw(STATE.key(robot), on_state)
            bus.subscribe_raw(HEALTH.key(robot, service="sim"), on_health)
            assert wait_until(lambda: {"sim", "gait"} <= bus.alive_services(0.3), 60.0), logs()
            time.sleep(1.0)  # trotting
            ack = bus.request(PUSH_REQUEST, Push(force_world_n=(0.0, 60.0, 0.0), duration_s=0.5))
            assert ack.accepted, ack.reason

            def faulted() -> bool:
                h = last_health()
                return h is not None and h.status == "fault"

            assert wait_until(faulted, 20.0), logs()
            h = last_health()
            assert h is not None and "fall at t=" in h.detail and h.extra["fault"] == 1.0

            def settled() -> bool:  # 3 s of sim time after the fault: it lies where it fell
                with lock:
                    stopped = [s.t_s for s in states if s.estop]
                    return bool(stopped) and states[-1].t_s > stopped[0] + 3.0

            assert wait_until(settled, 60.0), logs()
            with lock:
                after = [s for s in states if s.estop]
                first = next(i for i, s in enumerate(states) if s.estop)
                assert all(s.estop for s in states[first:])
            assert all(max(s.thrust_n) == 0.0 for s in after)
            tail = after[-250:]  # the last 0.5 s
            q = np.array([s.joint_pos_rad for s in tail])
            base = np.array([s.base_pos_m for s in tail])
            assert np.abs(q - q[0]).max() < 1e-3 and np.abs(base - base[0]).max() < 1e-3
            h = last_health()
            assert h is not None and h.drops.get("cmd/joints:fault", 0) > 100
            reply = bus.request(RESET, ResetRequest(seed=0))
            assert reply.ok
            with lock:
                health.clear()
            assert wait_until(
                lambda: (x := last_health()) is not None and x.status != "fault", 10.0
            )
            with lock:
                n = len(states)
            time.sleep(0.5)
            with lock:
                assert not any(s.estop for s in states[n + 5 :])
        assert all(c.proc.poll() is None for c in children), logs()
    finally:
        group.stop()
