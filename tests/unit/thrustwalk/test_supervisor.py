"""The restart policy of ``thrustwalk up``: doubling backoff, a limit per window, its health."""

from __future__ import annotations

import pytest

from shared.config.stack import SupervisorConfig
from thrustwalk.supervisor import RestartPolicy

CFG = SupervisorConfig(max_restarts=3, window_s=10.0, backoff_initial_s=0.5, backoff_max_s=1.5)


def test_backoff_doubles_up_to_its_cap_then_gives_up() -> None:
    p = RestartPolicy(CFG)
    assert p.on_exit("gait", -9, 0.0) == pytest.approx(0.5)
    assert p.due(0.4) == []
    assert p.due(0.5) == ["gait"]
    assert p.due(0.6) == []  # returned once
    assert p.on_exit("gait", -9, 1.0) == pytest.approx(2.0)  # 1.0 s
    assert p.on_exit("gait", 1, 3.0) == pytest.approx(4.5)  # 2.0 s capped at 1.5 s
    assert p.on_exit("gait", 1, 5.0) is None  # the fourth exit within 10 s
    assert p.health(5.0) == ("fault", "down after too many restarts: gait (exit 1)")
    assert p.restarts() == {"gait": 3}


def test_old_restarts_leave_the_window_and_health_recovers() -> None:
    p = RestartPolicy(CFG)
    p.on_exit("crd", -9, 0.0)
    status, detail = p.health(1.0)
    assert status == "degraded" and "crd x1 (last exit -9)" in detail
    assert p.health(10.5) == ("ok", "")
    assert p.on_exit("crd", -9, 20.0) == pytest.approx(20.5)  # backoff starts over


def test_restart_off_never_restarts() -> None:
    p = RestartPolicy(SupervisorConfig(restart=False))
    assert p.on_exit("mpc", 0, 0.0) is None
    assert p.health(0.0)[0] == "fault"


def test_invalid_policy_is_refused() -> None:
    with pytest.raises(ValueError, match="backoff_max_s"):
        SupervisorConfig(backoff_initial_s=2.0, backoff_max_s=1.0)
