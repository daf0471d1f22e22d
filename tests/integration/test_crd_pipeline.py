"""collect -> train -> eval offline end to end on the real stack (short episodes)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from services.mpc.service import resolve_from_checkpoint
from shared.config import load_stack
from shared.crd_checkpoint import load_checkpoint
from shared.crd_meta import EnsembleMeta, NetworkMeta
from thrustwalk.cli.main import main
from thrustwalk.provenance import code_version

pytestmark = [pytest.mark.integration, pytest.mark.slow]


def test_collect_train_eval(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    data, model_path = tmp_path / "data", tmp_path / "m.npz"
    short = ["--set", "crd.collect.duration_s=2.5", "--set", "crd.collect.push_start_s=[1.0, 1.5]"]
    assert main(["collect", "--episodes", "3", "--out", str(data), "--jobs", "2", *short]) == 0
    assert sorted(p.name for p in data.glob("*.mcap")) == [f"episode_000{i}.mcap" for i in range(3)]
    sidecar = json.loads((data / "episode_0000.json").read_text())
    assert sidecar["gait"] == "trot" and sidecar["metrics"]["ticks"] == 1251
    manifest = json.loads((data / "manifest.json").read_text())
    assert sidecar["code_version"] == manifest["code_version"] == code_version()

    train = ["train", "--data", str(data), "--out", str(model_path), "--json"]
    assert main([*train, "--set", "crd.train.max_epochs=2"]) == 0
    ckpt = load_checkpoint(model_path)
    assert isinstance(ckpt.meta, NetworkMeta) and ckpt.meta.data and ckpt.meta.mpc
    roles = ckpt.meta.data.split
    assert [len(r) for r in (roles.train, roles.val, roles.test)] == [1, 1, 1]
    # the MPC's calibration, measured on the training split, and the MPC that reads it
    full, zero = ckpt.meta.mpc.trust_z
    tau_s = ckpt.meta.mpc.residual_time_constant_s
    assert 0.0 < full < zero == pytest.approx(2.0 * full) and 0.002 <= tau_s <= 1.0
    from_ckpt = ["mpc.crd.trust_z=checkpoint", "mpc.crd.residual_time_constant_s=checkpoint"]
    cfg = load_stack([f"crd.checkpoint={model_path}", *from_ckpt])
    crd = resolve_from_checkpoint(cfg).mpc.crd
    assert crd.trust_z == (full, zero) and crd.residual_tau_s == tau_s
    capsys.readouterr()
    out = tmp_path / "eval"
    evaluate = ["eval", "offline", "--model", str(model_path), "--data", str(data)]
    assert main([*evaluate, "--json", "--out", str(out)]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["excluded_trained_episodes"] == 2  # train and val episodes are not held out
    assert result["episodes"] == [roles.test[0].name]
    assert (out / "e1_offline.png").stat().st_size > 10_000

    # an ensemble of the model with itself is measured exactly as the model was
    ens_path = tmp_path / "ens.npz"
    bundle = ["ensemble", str(model_path), str(model_path), "--data", str(data)]
    assert main([*bundle, "--out", str(ens_path)]) == 0
    ens = load_checkpoint(ens_path)
    assert isinstance(ens.meta, EnsembleMeta) and ens.meta.mpc and ens.meta.test_metrics
    assert len(ens.members) == 2 and ens.meta.data.split == roles
    assert ens.meta.mpc.trust_z == pytest.approx(ckpt.meta.mpc.trust_z)
    assert ens.meta.mpc.residual_time_constant_s == tau_s
    assert ckpt.meta.test_metrics
    assert ens.meta.test_metrics.rmse_crd_rad_s2 == pytest.approx(
        ckpt.meta.test_metrics.rmse_crd_rad_s2
    )
    assert ens.meta.test_metrics.contact_accuracy == pytest.approx(
        ckpt.meta.test_metrics.contact_accuracy
    )
    crd = resolve_from_checkpoint(load_stack([f"crd.checkpoint={ens_path}", *from_ckpt])).mpc.crd
    assert crd.trust_z == pytest.approx((full, zero))
    # fine-tuning an ensemble fine-tunes each member and writes the ensemble of the results
    tuned = tmp_path / "tuned.npz"
    fine_tune = [*train[:3], "--out", str(tuned), "--init", str(ens_path)]
    assert main([*fine_tune, "--set", "crd.train.max_epochs=1"]) == 0
    after = load_checkpoint(tuned)
    inits = [m.meta.init for m in after.members if isinstance(m.meta, NetworkMeta)]
    assert [i.model_id for i in inits if i] == [ckpt.model_id] * 2
    assert after.model_id.startswith("ens2-") and after.meta.mpc
    assert isinstance(after.meta, EnsembleMeta) and after.meta.result
    assert [r.epochs_run for r in after.meta.result.members] == [1, 1]
    # data the members were not trained on is refused with the reason
    other = tmp_path / "other"
    other.mkdir()
    (other / "episode_0000.mcap").write_bytes((data / "episode_0001.mcap").read_bytes())
    (other / "episode_0000.json").write_bytes((data / "episode_0001.json").read_bytes())
    capsys.readouterr()
    assert main([*bundle[:3], "--data", str(other), "--out", str(tmp_path / "x.npz")]) == 1
    assert "is not in the data (or differs)" in capsys.readouterr().err
