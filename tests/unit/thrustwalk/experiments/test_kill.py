"""The kill eval's judging: who rejoined when, and whether the robot stood."""

from __future__ import annotations

import math

import msgspec

from shared.messages import Health, RobotState
from tests.unit.services.mpc.test_loop import state
from thrustwalk.experiments.kill import KillProtocol, judge_states, rejoin_time


def _health(service: str, pid: int) -> Health:
    return Health(
        service=service, pid=pid, uptime_s=0.0, loop_hz=0.0, handler_us_p50=0.0,
        handler_us_p99=0.0, handled=0, drops={},
    )  # fmt: skip


def test_the_rejoin_is_the_first_report_of_a_new_pid_after_the_kill() -> None:
    health = [
        (9.0, _health("gait", 7)),  # before the kill
        (10.2, _health("gait", 7)),  # in flight from the old process
        (10.5, _health("mpc", 9)),
        (12.5, _health("gait", 8)),
        (13.0, _health("gait", 8)),
    ]
    assert rejoin_time("gait", 7, 10.0, health) == (2.5, 8)
    assert rejoin_time("crd", 5, 10.0, health) == (None, None)


def _state(height_m: float, roll_deg: float) -> RobotState:
    s = state(0)
    return msgspec.structs.replace(
        s,
        base_pos_m=(*s.base_pos_m[:2], height_m),
        base_rpy_rad=(math.radians(roll_deg), 0.0, 0.0),
    )


def test_standing_needs_every_state_high_and_level() -> None:
    p = KillProtocol()
    assert judge_states([_state(0.45, 2.0), _state(0.40, -5.0)], 0.47, p) == (0.4, 5.0, True)
    assert not judge_states([_state(0.45, 2.0), _state(0.30, 0.0)], 0.47, p)[2]  # too low
    assert not judge_states([_state(0.45, 25.0)], 0.47, p)[2]  # tipped
    assert judge_states([], 0.47, p) == (0.0, 0.0, False)  # nothing seen is not standing
