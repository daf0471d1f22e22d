"""``stack_profile``'s sampler attached to a real, busy Python process with the real py-spy."""

from __future__ import annotations

import signal
import subprocess
import sys

import pytest

from thrustwalk.benchmarks.profile import profile_process, py_spy_path

pytestmark = pytest.mark.integration
BUSY = """
def spin():
    x = 0
    while True:
        x += 1
print("ready", flush=True)
spin()
"""


def test_the_sampler_finds_the_line_a_process_spends_its_time_on() -> None:
    py_spy = py_spy_path()
    assert py_spy is not None, "py-spy is a dev dependency (./dev setup)"
    proc = subprocess.Popen(
        [sys.executable, "-c", BUSY], stdout=subprocess.PIPE, text=True, start_new_session=True
    )
    try:
        assert proc.stdout is not None and proc.stdout.readline() == "ready\n"  # interpreter up
        got = profile_process(proc.pid, 2, 100, py_spy)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
    assert got["samples"] > 100, got
    top = next(iter(got["lines"]))
    assert top.startswith("spin (<string>:"), got["lines"]
    in_spin = sum(share for line, share in got["lines"].items() if line.startswith("spin ("))
    assert in_spin > 0.9, got["lines"]  # the loop's two lines
    assert got["thread_cpu_percent"]["python"] > 50.0, got  # it spun a core
