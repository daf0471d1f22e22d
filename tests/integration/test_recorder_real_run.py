"""``thrustwalk run --record``: a lockstep run of the real stack, recorded by the recorder process.

Every tick's state and every controller's answer must be in the file, each topic with its
schema, and the file must be readable by mcap's own (seeking, indexed) reader.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from mcap.reader import make_reader

from shared.mcap_io import schema_for
from shared.mcap_read import iter_typed
from shared.topics import CMD_JOINTS, CMD_THRUST, GAIT_PHASE, HEALTH, MPC_DIAGNOSTICS, STATE

pytestmark = [pytest.mark.integration, pytest.mark.slow]
DURATION_S = 3.0


def test_recorded_lockstep_run_has_every_tick_and_schema(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    cmd = [
        sys.executable,
        "-m",
        "thrustwalk.cli.main",
        "run",
        "trot",
        "--duration",
        str(DURATION_S),
    ]
    cmd += ["--record", str(path), "--json", "--quiet"]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=900, check=False)
    assert done.returncode == 0, done.stdout + done.stderr
    metrics = json.loads(done.stdout.strip().splitlines()[-1])

    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.statistics is not None
    channels = {c.topic: c for c in summary.channels.values()}
    robot = "husky"
    for topic in (STATE, CMD_JOINTS, CMD_THRUST, MPC_DIAGNOSTICS, GAIT_PHASE):
        ch = channels[topic.key(robot)]
        schema = summary.schemas[ch.schema_id]
        assert (schema.encoding, schema.data) == ("jsonschema", schema_for(topic.msg_type))
    for service in ("sim", "gait", "mpc", "recorder"):
        assert HEALTH.key(robot, service=service) in channels

    state_ticks = [s.tick for _, s in iter_typed(path, STATE)]
    n_ticks = int(DURATION_S * 500) + 1
    assert sorted(set(state_ticks)) == list(range(n_ticks)), "a tick is missing"
    assert metrics["ticks"] == n_ticks
    resends = [
        h.extra.get("resends", 0.0) for _, h in iter_typed(path, HEALTH) if h.service == "sim"
    ]
    assert len(state_ticks) - n_ticks <= (resends[-1] if resends else 0.0) + 1
    joint_ticks = {c.tick for _, c in iter_typed(path, CMD_JOINTS)}
    assert joint_ticks >= set(range(n_ticks - 1)), "a joint command is missing"
    thrust_ticks = {c.tick for _, c in iter_typed(path, CMD_THRUST)}
    assert thrust_ticks >= set(range(0, n_ticks - 1, 5)), "a thrust command is missing"
    own = [h for _, h in iter_typed(path, HEALTH) if h.service == "recorder"]
    assert own and all(not h.drops for h in own), own[-1].drops if own else None
