"""web.rerun_log, the logging the rerun bridge and ``thrustwalk export`` share: what lands where."""

from __future__ import annotations

from pathlib import Path

import msgspec
import numpy as np
import pytest
import rerun as rr

from shared.config import load_stack
from shared.layout import JOINT_NAMES, LEGS
from shared.messages import CrdPrediction, MpcDiagnostics, RobotState
from shared.robot import load_robot
from tests.rrd import ns, read_rrd, scalars
from tests.samples import samples
from web import rerun_log as rl
from web.scene import prob_color
from web.signals import DEG

DT = 0.002
N = 40
PUSH_FROM, PUSH_TO = 10, 20  # ticks with a push acting


def _states() -> list[RobotState]:
    base = samples()[RobotState]
    assert isinstance(base, RobotState)
    out = []
    for i in range(N):
        push = (0.0, 15.0, 0.0) if PUSH_FROM <= i < PUSH_TO else (0.0, 0.0, 0.0)
        out.append(
            msgspec.structs.replace(
                base,
                tick=i,
                t_s=i * DT,
                base_rpy_rad=(0.01 * i, -0.002 * i, 0.0),
                thrust_n=(float(i), 0.0, 1.0, 2.0),
                push_force_world_n=push,
                foot_contact=(True, i % 2 == 0, True, False),
            )
        )
    return out


@pytest.fixture(scope="module")
def logged(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[RobotState]]:
    """States one by one (as the bridge logs), CRD and MPC in blocks (as export logs)."""
    path = tmp_path_factory.mktemp("rrd") / "log.rrd"
    cfg = load_stack([])
    model = load_robot(cfg)[0]
    rec = rr.RecordingStream("thrustwalk_test", recording_id="rerun_log")
    log = rl.RerunLog(rec, model, model.urdf_path, thrust_m_per_n=0.01, push_m_per_n=0.02)
    rec.save(path, default_blueprint=log.blueprint())
    log.log_robot()
    states = _states()
    for s in states:
        log.log_states([s])
    crd0, mpc0 = samples()[CrdPrediction], samples()[MpcDiagnostics]
    assert isinstance(crd0, CrdPrediction) and isinstance(mpc0, MpcDiagnostics)
    crd = [
        msgspec.structs.replace(crd0, tick=i, contact_prob=(0.0, 0.5, 1.0, i / N))
        for i in range(0, N, 5)
    ]
    mpc = [msgspec.structs.replace(mpc0, tick=i) for i in range(0, N, 5)]
    log.log_crd(crd, np.array([c.tick * DT for c in crd]))
    log.log_mpc(mpc, np.array([m.tick * DT for m in mpc]))
    log.log_mpc([msgspec.structs.replace(mpc0, pred_roll_rad=())], np.array([0.5]))  # skipped
    rec.flush()
    rec.disconnect()
    return path, states


def test_scalars_are_the_dashboards_values_at_sim_time(
    logged: tuple[Path, list[RobotState]],
) -> None:
    path, states = logged
    data = read_rrd(path)
    t_ns = ns([s.t_s for s in states])
    t, roll = scalars(data["/attitude/roll"]["Scalars:scalars"])
    assert np.array_equal(t, t_ns)
    assert np.array_equal(roll, np.array([s.base_rpy_rad[0] for s in states]) * DEG)
    _, fl = scalars(data["/thrust/FL"]["Scalars:scalars"])
    assert np.array_equal(fl, [s.thrust_n[0] for s in states])
    _, truth = scalars(data["/contact/FR/truth"]["Scalars:scalars"])
    assert np.array_equal(truth, [float(i % 2 == 0) for i in range(N)])
    t_prob, prob = scalars(data["/contact/RR/prob"]["Scalars:scalars"])
    assert np.array_equal(t_prob, ns(np.arange(0, N, 5) * DT))
    assert np.array_equal(prob, np.arange(0, N, 5) / N)
    # the MPC's first predicted roll is charted when it applies: tick time + horizon step
    mpc = samples()[MpcDiagnostics]
    assert isinstance(mpc, MpcDiagnostics)
    t_pred, pred = scalars(data["/attitude/mpc_pred_roll"]["Scalars:scalars"])
    assert np.array_equal(t_pred, ns(np.arange(0, N, 5) * DT + mpc.horizon_dt_s))
    assert np.array_equal(pred, np.full(len(pred), mpc.pred_roll_rad[0] * DEG))
    for entity in rl.SCALAR_ENTITIES:
        assert f"/{entity}" in data, entity


def test_the_robot_is_posed_by_named_frames(logged: tuple[Path, list[RobotState]]) -> None:
    path, states = logged
    data = read_rrd(path)
    base = data["/transforms/base"]
    assert {r[1][0] for r in base["Transform3D:parent_frame"]} == {rl.WORLD}
    assert {r[1][0] for r in base["Transform3D:child_frame"]} == {rl.BASE}
    translation = np.array([r[1][0] for r in base["Transform3D:translation"]])
    np.testing.assert_allclose(translation, [s.base_pos_m for s in states], atol=1e-6)
    for joint in JOINT_NAMES:
        rows = data[f"/transforms/{joint}"]["Transform3D:quaternion"]
        assert len(rows) == N, joint
    # overlays and push in explicit frames (a frame is per entity in rerun, not inherited)
    for entity, frame in ((rl.THRUST, rl.BASE), (rl.FEET, rl.BASE), (rl.PUSH, rl.WORLD)):
        assert data[f"/{entity}"]["CoordinateFrame:frame"] == [(None, [frame])]
    # the URDF's geometry is static
    assert any(p.startswith("/husky_beta/visual_geometries/") for p in data)


def test_push_arrow_only_while_a_push_acts(logged: tuple[Path, list[RobotState]]) -> None:
    path = logged[0]
    rows = read_rrd(path)["/push"]["Arrows3D:vectors"]
    counts = [len(v) for _, v in rows]
    assert counts == [int(PUSH_FROM <= i < PUSH_TO) for i in range(N)]
    vector = rows[PUSH_FROM][1][0]
    np.testing.assert_allclose(vector, [0.0, 15.0 * 0.02, 0.0], atol=1e-6)


def test_feet_and_thrust_arrows(logged: tuple[Path, list[RobotState]]) -> None:
    path, states = logged
    data = read_rrd(path)
    feet = data["/overlays/feet"]
    assert [len(v) for _, v in feet["Points3D:positions"]] == [len(LEGS)] * N
    colors = feet["Points3D:colors"]
    assert len(colors) == len(range(0, N, 5))
    r, g, b = prob_color(0.5)
    assert colors[0][1][1] == (r << 24) | (g << 16) | (b << 8) | 0xFF  # rerun packs RGBA
    arrows = data["/overlays/thrust"]["Arrows3D:vectors"]
    lengths = np.linalg.norm(np.array(arrows[7][1]), axis=1)
    np.testing.assert_allclose(lengths, np.array(states[7].thrust_n) * 0.01, atol=1e-6)


def test_sim_times_are_the_nearest_nanosecond() -> None:
    t = np.array([2.05, 2.054, 0.002 * 1029])
    assert (t * 1e9).astype(np.int64).tolist() != [2_050_000_000, 2_054_000_000, 2_058_000_000]
    assert rl.sim_ns(t).astype(np.int64).tolist() == [2_050_000_000, 2_054_000_000, 2_058_000_000]
