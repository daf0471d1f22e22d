"""``thrustwalk status``: the lines under the table (why not ok, the plant's deadlines)."""

from __future__ import annotations

from thrustwalk.cli.status import notes


def test_notes_say_why_a_service_is_not_ok_and_show_the_plants_deadlines() -> None:
    table: dict[str, dict[str, object]] = {
        "gait": {"status": "ok", "detail": "", "extra": {"tick": 5.0}},
        "sim": {
            "status": "degraded",
            "detail": "deadline misses: 15.1 % of ticks in the last 2 s (> 5 %): 3 late, 148 skipped",
            "extra": {
                "overruns": 3.0,
                "skipped_ticks": 148.0,
                "deadline_miss_rate": 0.151,
                "joint_cmd_age_max_ticks": 1.0,
                "thrust_cmd_age_max_ticks": 6.0,
            },
        },
        "router": {"status": None, "detail": ""},
    }
    lines = notes(table)
    assert lines[0].startswith("sim: degraded: deadline misses: 15.1 %")
    assert lines[1] == (
        "sim: deadlines: 3 late, 148 skipped, 15.1 % missed in the window; "
        "oldest commands applied: joints 1, thrust 6 ticks"
    )
    assert len(lines) == 2
