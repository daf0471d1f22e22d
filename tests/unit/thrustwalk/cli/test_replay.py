"""``thrustwalk replay`` helpers: robot renaming, topic exclusion, the send schedule."""

from __future__ import annotations

from pathlib import Path

import msgspec
import pytest

from thrustwalk.benchmarks.sample import sample_state
from thrustwalk.cli.push import parse_force
from thrustwalk.cli.recover import default_out
from thrustwalk.cli.replay import excluded, rename_robot, schedule, state_copy_key


def test_rename_robot_rewrites_only_the_robot_segment() -> None:
    assert rename_robot("thrustwalk/husky/state", "b") == "thrustwalk/b/state"
    assert rename_robot("thrustwalk/husky/health/sim", "b") == "thrustwalk/b/health/sim"
    assert rename_robot("thrustwalk/husky/state", None) == "thrustwalk/husky/state"
    assert rename_robot("other/husky/state", "b") == "other/husky/state"


def test_exclude_globs_match_the_topic_part() -> None:
    assert excluded("thrustwalk/husky/control/mode", ["control/*"])
    assert not excluded("thrustwalk/husky/state", ["control/*"])
    assert excluded("thrustwalk/husky/health/sim", ["health/*", "x"])


def test_schedule_scales_log_time_deltas() -> None:
    msgs = [("a", 1_000_000_000, b"1"), ("b", 1_500_000_000, b"2"), ("a", 3_000_000_000, b"3")]
    assert list(schedule(msgs, 2.0)) == [(0.0, "a", b"1"), (0.25, "b", b"2"), (1.0, "a", b"3")]


def test_push_force_parsing() -> None:
    assert parse_force("0,15,0") == (0.0, 15.0, 0.0)
    assert parse_force(" -1.5, 2 ,0 ") == (-1.5, 2.0, 0.0)
    for bad in ("1,2", "a,b,c"):
        with pytest.raises(Exception, match="force"):
            parse_force(bad)


def test_recover_default_output_name() -> None:
    assert default_out(Path("/r/run.mcap")) == Path("/r/run.recovered.mcap")


def test_states_on_mpc_ticks_are_published_again_on_the_mpc_rate_key() -> None:
    payload = msgspec.json.encode(sample_state(10))
    assert state_copy_key("thrustwalk/husky/state", payload, 5) == "thrustwalk/husky/state/mpc_rate"
    assert state_copy_key("thrustwalk/husky/state", payload, 4) is None  # not an MPC tick
    assert state_copy_key("thrustwalk/husky/cmd/joints", b"{}", 5) is None
    assert state_copy_key("thrustwalk/husky/health", b"{}", 5) is None
