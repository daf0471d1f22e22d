"""The restart policy of ``thrustwalk up`` (doubling backoff, a limit per window, its health)
and its watchdog for processes that run but stopped reporting."""

from __future__ import annotations

import pytest

from shared.config.stack import SupervisorConfig
from thrustwalk.supervisor import RestartPolicy, Watchdog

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


WATCH = SupervisorConfig(start_timeout_s=30.0, silent_timeout_s=10.0)


def test_a_process_that_never_reports_is_hung_after_the_start_timeout_once() -> None:
    w = Watchdog(WATCH)
    w.started("dashboard", 101, 0.0)
    assert w.hung(29.0) == []
    assert w.hung(31.0) == [("dashboard", 101, "no Health since its start for 31 s")]
    assert w.hung(40.0) == []  # named once


def test_a_process_that_stops_reporting_is_hung_after_the_silent_timeout() -> None:
    w = Watchdog(WATCH)
    w.started("gait", 7, 0.0)
    w.reported(7, 2.0)
    assert w.reporting() == {"gait"}
    assert w.hung(11.0) == []
    assert w.hung(12.5) == [("gait", 7, "no Health for 10 s")]


def test_a_replacement_starts_clean_and_strangers_do_not_count() -> None:
    w = Watchdog(WATCH)
    w.started("mpc", 1, 0.0)
    w.reported(1, 1.0)
    w.exited(1)
    w.started("mpc", 2, 50.0)
    w.reported(999, 51.0)  # some other process's Health
    assert w.reporting() == set()
    assert w.hung(79.0) == []
    assert w.hung(81.0) == [("mpc", 2, "no Health since its start for 31 s")]


def test_zero_turns_the_check_off() -> None:
    w = Watchdog(SupervisorConfig(start_timeout_s=0.0, silent_timeout_s=0.0))
    w.started("crd", 3, 0.0)
    assert w.hung(1e6) == []
    w.reported(3, 1.0)
    assert w.hung(1e6) == []
