"""``/proc`` CPU accounting: stat parsing, process trees, and a meter over a real window."""

from __future__ import annotations

import os
import time

from thrustwalk.benchmarks.procstat import (
    CLK_TCK,
    CpuMeter,
    ProcStat,
    descendants,
    group_members,
    parse_stat,
    read_stat,
)


def test_parse_stat_reads_times_even_when_the_name_has_spaces_and_parentheses() -> None:
    fields = ["S", "7", "42"] + ["0"] * 8 + ["100", "20", "3", "4"] + ["0"] * 30
    stat = parse_stat(f"1234 (web (x) y) {' '.join(fields)}")
    assert (stat.pid, stat.comm, stat.ppid, stat.pgid, stat.ticks) == (
        1234,
        "web (x) y",
        7,
        42,
        127,
    )
    assert stat.state == "S"
    assert stat.cpu_s == 127 / CLK_TCK


def test_descendants_walk_the_whole_tree_and_nothing_else() -> None:
    stats = [
        ProcStat(1, "init", 0, 1, 0),
        ProcStat(10, "up", 1, 10, 0),
        ProcStat(11, "sim", 10, 11, 0),
        ProcStat(12, "helper", 11, 11, 0),
        ProcStat(20, "other", 1, 20, 0),
    ]
    assert sorted(s.pid for s in descendants(10, stats)) == [11, 12]
    assert [s.pid for s in group_members(11)(stats)] == [11, 12]


def test_meter_counts_this_process_busy_over_its_window() -> None:
    me = os.getpid()
    own = read_stat(me)
    assert own is not None and own.pid == me
    meter = CpuMeter({"me": lambda stats: [s for s in stats if s.pid == me], "none": lambda _s: []})
    meter.start(time.monotonic())
    t0 = time.process_time()
    while time.process_time() - t0 < 0.3:
        pass
    cpu = meter.stop(time.monotonic())
    assert cpu["none"] == 0.0
    assert cpu["me"] > 20.0  # busy the whole window: ~100 % of one core
