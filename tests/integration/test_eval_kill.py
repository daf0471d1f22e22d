"""``thrustwalk eval kill`` on the real stack: a killed gait is restarted, the plant makes its
controlled stop while the gait is silent, the robot stands throughout, and SIGKILL of ``up``
leaves nothing running."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

pytestmark = [pytest.mark.integration, pytest.mark.slow]


def test_a_killed_gait_rejoins_with_the_robot_standing_and_up_leaves_nothing() -> None:
    cmd = [sys.executable, "-m", "thrustwalk.cli.main", "eval", "kill", "--targets", "gait"]
    cmd += ["--watch-s", "25", "--json"]  # long enough for a restart on a loaded machine
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600, check=False)
    assert done.stdout, done.stderr
    result = json.loads(done.stdout)
    (trial,) = result["trials"]
    assert trial["target"] == "gait" and trial["new_pid"] not in (None, trial["old_pid"])
    assert trial["rejoined_s"] is not None
    assert trial["standing"], trial
    assert trial["lost_stops"] == 1, trial  # silent controllers: one controlled stop
    assert "e-stop" not in trial["sim_status"], trial  # released by the new gait's commands
    assert result["up_left_after_s"] is not None
    assert done.returncode == 0, done.stderr
