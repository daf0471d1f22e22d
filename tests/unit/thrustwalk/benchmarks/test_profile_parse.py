"""Reading py-spy's collapsed stacks and /proc's threads into what ``stack_profile`` reports."""

from __future__ import annotations

import os
from pathlib import Path

from thrustwalk.benchmarks.profile import parse_collapsed, summarise, thread_ticks

ROOT = Path("/srv/thrustwalk")
SITE = "/srv/thrustwalk/.venv/lib/python3.11/site-packages"
MAIN = "<module> (services/sim/__main__.py:6);run (/srv/thrustwalk/services/sim/service.py:90)"
RAW = f"""\
{MAIN};_step (/srv/thrustwalk/services/sim/service.py:120) 60
{MAIN};put ({SITE}/zenoh/__init__.py:33) 30
<module> (services/sim/__main__.py:6);_step (/srv/thrustwalk/services/sim/service.py:120) 10
{MAIN};Event.wait (/usr/lib/python3.11/threading.py:629);Condition.wait (threading.py:331) 40
not a stack line
truncated;frame (x.py:1) seven
"""


def test_leaf_frames_are_counted_across_stacks() -> None:
    leaves = parse_collapsed(RAW)
    assert leaves == {
        "_step (/srv/thrustwalk/services/sim/service.py:120)": 70,
        f"put ({SITE}/zenoh/__init__.py:33)": 30,
        "Condition.wait (threading.py:331)": 40,
    }


def test_shares_by_line_and_by_file_without_the_waits() -> None:
    got = summarise(parse_collapsed(RAW), root=ROOT)
    assert got["samples"] == 100 and got["waiting"] == 40
    assert got["lines"] == {
        "_step (services/sim/service.py:120)": 0.7,
        "put (zenoh/__init__.py:33)": 0.3,
    }
    assert got["files"] == {"services/sim/service.py": 0.7, "zenoh/__init__.py": 0.3}


def test_no_samples_gives_zero_shares() -> None:
    got = summarise(parse_collapsed(""), root=ROOT)
    assert got == {"samples": 0, "waiting": 0, "lines": {}, "files": {}}


def test_this_process_threads_are_read_with_their_cpu_time() -> None:
    sum(i * i for i in range(200_000))  # a few clock ticks of CPU at least
    ticks = thread_ticks(os.getpid())  # by name: "python", or the console script's ("pytest")
    assert ticks and sum(ticks.values()) > 0, ticks
