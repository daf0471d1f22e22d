"""A real lockstep recording: its Foxglove frames, and its rerun export read back with rerun.

One short episode of the real stack (push scenario, CRD controller, 2.3 s of sim time so the
push at 2.0 s is in it) is recorded once for the module; the recorder writes the Foxglove
channel, ``thrustwalk export`` converts the file, rerun's own CLI verifies it and rerun's chunk
API reads it back.
"""

from __future__ import annotations

import json
import subprocess
import sys
from itertools import pairwise
from pathlib import Path

import jsonschema
import numpy as np
import pytest

from shared.config.recorder import RecorderConfig
from shared.foxglove import SCHEMA_NAME, schema_data, tf_key
from shared.layout import FOOT_LINKS, JOINT_NAMES, LEGS
from shared.mcap_read import iter_records, iter_typed
from shared.messages import CrdPrediction, RobotState
from shared.topics import CRD_PREDICTION, STATE
from tests.foxglove_frames import in_base
from tests.rrd import ns, read_rrd, scalars
from thrustwalk.episode import EpisodeSpec, run_episode
from web import rerun_log as rl
from web.signals import DEG

pytestmark = pytest.mark.integration
ROBOT = "husky"
DURATION_S = 2.3


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("export") / "push.mcap"
    spec = EpisodeSpec(scenario="push", controller="crd", duration_s=DURATION_S, record=path)
    result = run_episode(spec, log_out=None)
    assert not result.metrics["fell"]
    return path


@pytest.fixture(scope="module")
def states(recording: Path) -> list[tuple[int, RobotState]]:
    return list(iter_typed(recording, STATE, robot=ROBOT))


@pytest.fixture(scope="module")
def exported(recording: Path) -> Path:
    out = recording.with_suffix(".rrd")
    cli = [sys.executable, "-m", "thrustwalk.cli.main", "export", str(recording)]
    done = subprocess.run(
        [*cli, "--rerun", str(out)], capture_output=True, text=True, timeout=120, check=False
    )
    assert done.returncode == 0, done.stdout + done.stderr
    assert "exported" in done.stdout
    return out


def test_the_recording_has_valid_foxglove_frames_at_tf_hz(
    recording: Path, states: list[tuple[int, RobotState]]
) -> None:
    validator = jsonschema.Draft202012Validator(json.loads(schema_data()))
    frames: dict[int, dict[str, object]] = {}
    for rec in iter_records(recording):
        if rec.key == tf_key(ROBOT):
            assert (rec.schema_name, rec.schema_data) == (SCHEMA_NAME, schema_data())
            message = json.loads(rec.payload)
            validator.validate(message)
            frames[rec.log_time_ns] = message
    # every state is recorded; a state gets frames once 1/tf_hz of log time has passed
    period_ns = round(1e9 / RecorderConfig().tf_hz)
    assert set(frames) <= {t for t, _ in states} and len(states) > 1000
    last = None
    for t_ns, state in states:
        if t_ns not in frames:
            assert last is not None and t_ns - last < period_ns, "a state due for frames"
            continue
        assert last is None or t_ns - last >= period_ns
        last = t_ns
        # the links placed by the frames are where the simulator put the feet
        message = frames[t_ns]
        feet = np.array([in_base(message, f)[:3, 3] for f in FOOT_LINKS])
        np.testing.assert_allclose(
            feet, np.reshape(state.foot_pos_body_m, (4, 3)), rtol=0, atol=1e-6
        )
    # frames are at most one period plus one state's gap apart, in log (wall) time, which
    # lockstep may run faster than real
    span_ns = states[-1][0] - states[0][0]
    gap_ns = max(b - a for (a, _), (b, _) in pairwise(states))
    assert len(frames) > 10 and len(frames) >= span_ns // (period_ns + gap_ns)


def test_rerun_verifies_the_exported_file(exported: Path) -> None:
    done = subprocess.run(
        [sys.executable, "-m", "rerun_cli", "rrd", "verify", str(exported)],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert done.returncode == 0, done.stdout + done.stderr


def test_the_export_reads_back_with_scalars_and_transforms(
    exported: Path, recording: Path, states: list[tuple[int, RobotState]]
) -> None:
    data = read_rrd(exported)
    s = [m for _, m in states]
    t_ns = ns([m.t_s for m in s])
    for entity in rl.SCALAR_ENTITIES:
        assert f"/{entity}" in data, entity
    t, roll = scalars(data["/attitude/roll"]["Scalars:scalars"])
    assert np.array_equal(t, t_ns)
    assert np.array_equal(roll, np.array([m.base_rpy_rad[0] for m in s]) * DEG)
    for i, leg in enumerate(LEGS):
        _, thrust = scalars(data[f"/thrust/{leg}"]["Scalars:scalars"])
        assert np.array_equal(thrust, [m.thrust_n[i] for m in s])
    assert max(m.thrust_n[0] for m in s) > 1.0  # the CRD controller thrusts
    crd = [c for _, c in iter_typed(recording, CRD_PREDICTION, robot=ROBOT)]
    tick_time = {m.tick: m.t_s for m in s}
    t_prob, prob = scalars(data["/contact/FL/prob"]["Scalars:scalars"])
    assert np.array_equal(t_prob, ns([tick_time[c.tick] for c in crd]))
    assert np.array_equal(prob, [c.contact_prob[0] for c in crd])
    assert isinstance(crd[0], CrdPrediction)
    # transforms: the base pose and one row per state for each of the 12 joints
    base = data["/transforms/base"]
    assert [r[0] for r in base["Transform3D:translation"]] == t_ns.tolist()
    np.testing.assert_allclose(
        [r[1][0] for r in base["Transform3D:translation"]],
        [m.base_pos_m for m in s],
        atol=1e-6,
    )
    for joint in JOINT_NAMES:
        assert len(data[f"/transforms/{joint}"]["Transform3D:quaternion"]) == len(s), joint
    # the push (2.0 s to 2.5 s) shows as one arrow while it acts
    pushing = [any(m.push_force_world_n) for m in s]
    assert any(pushing)
    arrows = [len(v) for _, v in data["/push"]["Arrows3D:vectors"]]
    assert arrows == [int(p) for p in pushing]
