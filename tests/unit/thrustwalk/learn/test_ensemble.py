"""The CRD ensemble: what it averages, that its message fields stay consistent, and its file."""

from __future__ import annotations

from pathlib import Path

import msgspec
import numpy as np
import pytest
from msgspec import UNSET

from services.crd.core import CrdPredictor
from services.crd.infer import CrdInference
from services.crd.model import CrdEnsemble, open_inference
from shared.config import load_stack
from shared.crd_checkpoint import (
    Checkpoint,
    CheckpointError,
    load_checkpoint,
    random_checkpoint,
    save_checkpoint,
)
from shared.crd_meta import (
    DataBlock,
    EnsembleMeta,
    EpisodeRecord,
    MpcCalibration,
    NetworkMeta,
    Nominal,
    SampleCounts,
    SplitRecord,
    trained_config,
)
from shared.features import N_FEATURES
from tests.unit.crd_helpers import random_state, robot, stack
from thrustwalk.learn.ensemble import build_ensemble, ensemble_checkpoint

ROLES = ("train", "val", "test")


def _member(seed: int, data_hash: str = "ab" * 32) -> Checkpoint:
    """A random network whose normalisation is not the identity, with the provenance an
    ensemble reads: a data block and the target definition of the default config."""
    ckpt = random_checkpoint(seed=seed)
    rng = np.random.default_rng(seed)
    ckpt.arrays["feat_mean"] = rng.normal(0, 0.3, (1, N_FEATURES)).astype(np.float32)
    ckpt.arrays["feat_std"] = rng.uniform(0.5, 2.0, (1, N_FEATURES)).astype(np.float32)
    split = SplitRecord(
        **{r: (EpisodeRecord(name=f"{r}.mcap", sha256="0" * 64, gait="trot"),) for r in ROLES}
    )
    counts = SampleCounts(train=10, val=10, test=10)
    config = trained_config(stack().crd)
    ckpt.meta = msgspec.structs.replace(
        ckpt.meta,
        data=DataBlock(dir="data", hash=data_hash, n_episodes=3, n_samples=counts, split=split),
        config=msgspec.structs.replace(
            config, train=msgspec.structs.replace(config.train, seed=seed)
        ),
        nominal=Nominal(rotor_drag=True),
        target_window_ticks=5,
    )
    return ckpt


def _without_fallen(ckpt: Checkpoint) -> None:
    """``ckpt`` as trained before crd.data.fallen existed."""
    meta = ckpt.meta
    assert isinstance(meta, NetworkMeta) and meta.config
    data = msgspec.structs.replace(meta.config.data, fallen=UNSET)
    ckpt.meta = msgspec.structs.replace(
        meta, config=msgspec.structs.replace(meta.config, data=data)
    )


def _inputs(seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    features = rng.normal(size=(4, N_FEATURES))
    lever = rng.normal(0, 0.2, (4, 3))
    return features, lever, np.linalg.inv(np.diag([0.06, 0.2, 0.22]))


def _models() -> tuple[CrdEnsemble, list[CrdInference]]:
    ckpt = ensemble_checkpoint([_member(3), _member(4), _member(5)])
    ens = open_inference(ckpt, dtype=np.float64)
    assert isinstance(ens, CrdEnsemble)
    return ens, [CrdInference(m, dtype=np.float64) for m in ckpt.members]


def test_residual_and_jacobian_are_the_members_means() -> None:
    ens, members = _models()
    x, d, i = _inputs()
    got = ens.predict(x, d, i)
    want = np.mean([m.predict(x, d, i).residual_rad_s2 for m in members], axis=0)
    np.testing.assert_allclose(got.residual_rad_s2, want, rtol=1e-12, atol=1e-12)
    jac = ens.thrust_jacobian(x, d, i, forward_done=True)
    want_jac = np.mean([m.thrust_jacobian(x, d, i) for m in members], axis=0)
    np.testing.assert_allclose(jac, want_jac, rtol=1e-12, atol=1e-12)
    assert np.abs(jac).max() > 0.0


def test_reported_forces_and_contacts_reproduce_the_residual() -> None:
    """C = mean C, F = mean(C F) / mean C: so I⁻¹ Σ C d × F is still the residual."""
    ens, members = _models()
    x, d, i = _inputs(1)
    p = ens.predict(x, d, i)
    c = np.asarray(p.contact_prob)
    np.testing.assert_allclose(c, np.mean([m.predict(x, d, i).contact_prob for m in members], 0))
    force = np.asarray(p.force_body_n).reshape(4, 3)
    residual = i @ np.cross(d, force * c[:, None]).sum(axis=0)
    np.testing.assert_allclose(residual, p.residual_rad_s2, rtol=1e-10, atol=1e-12)


def test_the_batched_path_equals_the_per_tick_path() -> None:
    ens, _ = _models()
    rng = np.random.default_rng(2)
    xs = rng.normal(size=(5, 4, N_FEATURES))
    d = np.tile(rng.normal(0, 0.2, (4, 3)), (5, 1, 1))
    i = np.tile(np.linalg.inv(np.diag([0.06, 0.2, 0.22])), (5, 1, 1))
    force, contact, residual = ens.residual_batch(xs, d, i)
    for k in range(5):
        p = ens.predict(xs[k], d[k], i[k])
        np.testing.assert_allclose(residual[k], p.residual_rad_s2, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(contact[k], p.contact_prob, rtol=1e-12)
        np.testing.assert_allclose(force[k].ravel(), p.force_body_n, rtol=1e-10, atol=1e-12)


def test_feature_z_is_the_members_largest() -> None:
    ens, members = _models()
    x, _, _ = _inputs(3)
    assert ens.feature_z(x) == max(m.feature_z(x) for m in members)
    assert float(np.abs(ens.feature_z_scores(x)).max()) == pytest.approx(ens.feature_z(x))
    batch = np.stack([x, 2 * x])
    assert ens.feature_z_scores(batch).shape == (2, 4, N_FEATURES)


def test_one_member_is_that_member() -> None:
    member = _member(7)
    ens = open_inference(ensemble_checkpoint([member]))
    alone = CrdInference(member)
    x, d, i = _inputs(4)
    assert ens.predict(x, d, i).residual_rad_s2 == pytest.approx(
        alone.predict(x, d, i).residual_rad_s2, rel=1e-6
    )


def test_the_crd_core_runs_an_ensemble() -> None:
    model, params = robot()
    ckpt = ensemble_checkpoint([_member(3), _member(4)])
    pred = CrdPredictor(model, params, open_inference(ckpt)).predict(
        random_state(np.random.default_rng(0), tick=9)
    )
    assert pred.model_id == ckpt.model_id and pred.model_id.startswith("ens2-abababab-")
    assert len(pred.residual_thrust_jacobian) == 12 and pred.feature_z_max > 0.0


def test_ensemble_file_round_trip(tmp_path: Path) -> None:
    ckpt = ensemble_checkpoint([_member(3), _member(4)])
    mpc = MpcCalibration(trust_z=(1.0, 2.0), residual_time_constant_s=0.01)
    ckpt.meta = msgspec.structs.replace(ckpt.meta, mpc=mpc)
    save_checkpoint(tmp_path / "e.npz", ckpt)
    back = load_checkpoint(tmp_path / "e.npz")
    assert back.model_id == ckpt.model_id and not back.arrays and len(back.members) == 2
    assert back.meta.mpc == mpc and back.meta == ckpt.meta and type(back.meta) is EnsembleMeta
    for a, b in zip(ckpt.members, back.members, strict=True):
        assert a.model_id == b.model_id and a.meta == b.meta
        assert sorted(a.arrays) == sorted(b.arrays)
        for name, arr in a.arrays.items():
            np.testing.assert_array_equal(arr, b.arrays[name])
    # a plain checkpoint still loads as one network
    save_checkpoint(tmp_path / "one.npz", _member(3))
    assert not load_checkpoint(tmp_path / "one.npz").members


def test_a_broken_member_or_a_stray_array_is_refused(tmp_path: Path) -> None:
    bad = _member(4)
    bad.arrays["trunk.0.weight"] = bad.arrays["trunk.0.weight"][:, :-1]
    save_checkpoint(tmp_path / "bad.npz", ensemble_checkpoint([_member(3), bad]))
    with pytest.raises(CheckpointError, match=r"member 1: trunk\.0\.weight has shape"):
        load_checkpoint(tmp_path / "bad.npz")
    one = ensemble_checkpoint([_member(3)])
    stray = Checkpoint({"x": np.zeros(1, np.float32)}, one.meta, one.members)
    save_checkpoint(tmp_path / "stray.npz", stray)
    with pytest.raises(CheckpointError, match=r"\['x'\] belong to no ensemble member"):
        load_checkpoint(tmp_path / "stray.npz")


def test_members_of_different_data_or_nested_ensembles_are_refused() -> None:
    with pytest.raises(CheckpointError, match=r"\(their data.hash differ"):
        ensemble_checkpoint([_member(3), _member(4, data_hash="cd" * 32)])
    other_target = _member(4)
    other_target.meta = msgspec.structs.replace(other_target.meta, target_window_ticks=1)
    with pytest.raises(CheckpointError, match=r"\(their target_window_ticks differ"):
        ensemble_checkpoint([_member(3), other_target])
    ens = ensemble_checkpoint([_member(3), _member(4)])
    assert isinstance(ens.meta, EnsembleMeta) and ens.meta.target_window_ticks == 5
    assert ens.meta.config.data == trained_config(stack().crd).data
    assert ens.meta.member_ids == ("random-shared-s3", "random-shared-s4")
    with pytest.raises(CheckpointError, match="single network"):
        ensemble_checkpoint([ensemble_checkpoint([_member(3)])])
    with pytest.raises(CheckpointError, match="at least one member"):
        ensemble_checkpoint([])


def test_an_ensemble_is_not_measured_against_another_target(tmp_path: Path) -> None:
    """The members' crd.data and target window must be the config's (else its test metrics
    and calibration would be of another target); refused before any data is read."""
    paths = []
    for seed in (3, 4):
        paths.append(tmp_path / f"m{seed}.npz")
        save_checkpoint(paths[-1], _member(seed))
    other = load_stack(["crd.data.moment_reference=com"])
    with pytest.raises(CheckpointError, match=r"other crd.data settings \(moment_reference\)"):
        build_ensemble(paths, tmp_path / "no-data", other)
    with pytest.raises(CheckpointError, match="target window is 5 ticks, this config's"):
        build_ensemble(paths, tmp_path / "no-data", load_stack(["mpc.dt_s=0.02"]))
    with pytest.raises(CheckpointError, match=r"other crd.data settings \(fallen\)"):
        build_ensemble(paths, tmp_path / "no-data", load_stack(["crd.data.fallen=drop"]))


def test_members_trained_before_crd_data_fallen_existed_ran_truncate(tmp_path: Path) -> None:
    """The shipped model's members predate the field: they match its default, not ``drop``."""
    paths = []
    for seed in (3, 4):
        member = _member(seed)
        _without_fallen(member)
        paths.append(tmp_path / f"m{seed}.npz")
        save_checkpoint(paths[-1], member)
    with pytest.raises(FileNotFoundError):  # past the target check, at reading the data
        build_ensemble(paths, tmp_path / "no-data", stack())
    with pytest.raises(CheckpointError, match=r"other crd.data settings \(fallen\)"):
        build_ensemble(paths, tmp_path / "no-data", load_stack(["crd.data.fallen=drop"]))
