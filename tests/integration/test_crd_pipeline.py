"""collect -> train -> eval offline end to end on the real stack (short episodes), and the
residual formula against the simulator WHILE WALKING: with the recorded ground-truth contact
forces, I⁻¹ Σ d_i × F_i explains most of ω̇_true - ω̇_nominal."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from services.crd.checkpoint import load_checkpoint
from services.crd.episodes import load_episodes
from services.crd.evaluate import oracle_residual
from shared.cli.main import main
from tests.unit.crd_helpers import robot, stack

pytestmark = [pytest.mark.integration, pytest.mark.slow]


def test_collect_train_eval(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    data, model_path = tmp_path / "data", tmp_path / "m.npz"
    short = ["--set", "crd.collect.duration_s=2.5", "--set", "crd.collect.push_start_s=[1.0, 1.5]"]
    assert main(["collect", "--episodes", "3", "--out", str(data), "--jobs", "2", *short]) == 0
    assert sorted(p.name for p in data.glob("*.mcap")) == [f"episode_000{i}.mcap" for i in range(3)]
    sidecar = json.loads((data / "episode_0000.json").read_text())
    assert sidecar["gait"] == "trot" and sidecar["metrics"]["ticks"] == 1251

    model, params = robot()
    cfg = stack()
    episodes = load_episodes(data, model, params, cfg.crd.data, cfg.rates.control_dt_s)
    for ep in episodes:
        s = ep.samples.take(np.flatnonzero(ep.samples.t_s > 0.8))  # walking
        oracle = oracle_residual(s)
        assert oracle is not None
        err = np.sqrt(np.mean((s.target - oracle) ** 2, axis=0))
        size = np.sqrt(np.mean(s.target**2, axis=0))
        assert np.all(err < 0.5 * size), (ep.name, err, size)

    train = ["train", "--data", str(data), "--out", str(model_path), "--json"]
    assert main([*train, "--set", "crd.train.max_epochs=2"]) == 0
    ckpt = load_checkpoint(model_path)
    roles = ckpt.meta["data"]["split"]
    assert [len(roles[r]) for r in ("train", "val", "test")] == [1, 1, 1]
    capsys.readouterr()
    out = tmp_path / "eval"
    evaluate = ["eval", "offline", "--model", str(model_path), "--data", str(data)]
    assert main([*evaluate, "--json", "--out", str(out)]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["excluded_trained_episodes"] == 2  # train and val episodes are not held out
    assert result["episodes"] == [roles["test"][0]["name"]]
    assert (out / "e1_offline.png").stat().st_size > 10_000
