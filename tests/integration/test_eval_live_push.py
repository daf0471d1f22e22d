"""``thrustwalk eval live-push`` on real processes, tiny: two pushes with a short window.

It must start the realtime stack, judge every push with the sweep's criterion, print the live
rate beside the lockstep sweep's (with n and source) and leave nothing running. No assertion on
the rates themselves: a loaded machine's realtime stack may well do worse.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from thrustwalk.benchmarks.procstat import all_stats, cmdline

pytestmark = [pytest.mark.integration, pytest.mark.slow]


def test_live_push_judges_each_push_and_prints_both_rates() -> None:
    out = subprocess.run(
        [
            *(sys.executable, "-m", "thrustwalk.cli.main", "eval", "live-push"),
            *("--pushes", "2", "--protocol-set", "window_s=1.0", "--json"),
        ],
        capture_output=True,
        text=True,
        check=False,
        timeout=600,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    doc = json.loads(out.stdout.splitlines()[-1])
    trials = doc["trials"]
    assert len(trials) == 2
    for t in trials:
        assert t["error"] is None, t
        assert t["recovered"] in (True, False) and t["fell"] in (True, False)
        assert t["onset_s"] is not None and t["states"] > 0
        assert t["direction"] in ("+x", "-x", "+y", "-y")
    assert trials[0]["reset_before"]  # the first push starts a fresh episode, like the sweep's
    live, ref = doc["live"], doc["lockstep_sweep"]
    assert live["n"] == 2 and live["success_rate"] is not None
    assert ref["n"] > 0 and ref["success_rate"] is not None and ref["source"]
    rt = doc["realtime"]  # the MPC's fallbacks told apart by cause, from its diagnostics
    assert set(rt["mpc_fallbacks_by_kind"]) <= {"missing", "late", "other"}
    assert sum(rt["mpc_fallback_reasons"].values()) <= sum(rt["mpc_fallbacks_by_kind"].values())
    leftover = [s.pid for s in all_stats() if "robot=live_push" in " ".join(cmdline(s.pid))]
    assert not leftover, "stack processes left running"
