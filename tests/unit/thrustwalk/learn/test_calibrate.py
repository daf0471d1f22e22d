"""The MPC calibration a model carries: trust region and residual memory from its training split."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from services.crd.infer import CrdInference
from services.mpc.service import build_loop, resolve_from_checkpoint
from shared.config import load_stack
from shared.crd_checkpoint import CheckpointError, random_checkpoint, save_checkpoint
from shared.features import N_FEATURES
from thrustwalk.learn.calibrate import (
    fit_time_constant,
    max_feature_z,
    residual_autocorrelation,
    trust_region,
)


def _ar1(phi: float, n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 3) independent AR(1) series with coefficient ``phi`` on every axis."""
    r = np.zeros((n, 3))
    noise = rng.normal(size=(n, 3))
    for k in range(1, n):
        r[k] = phi * r[k - 1] + noise[k]
    return r


def test_autocorrelation_of_an_ar1_target_decays_as_its_coefficient_and_tau_follows() -> None:
    rng = np.random.default_rng(0)
    phi, step, dt_s = 0.6, 2, 0.01  # per tick; an MPC step is 2 ticks, so per step 0.36
    targets = [_ar1(phi, 20_000, rng) for _ in range(3)]
    corr = residual_autocorrelation(targets, step_ticks=step, horizon_steps=6)
    assert corr.shape == (7, 3)
    assert corr[0] == pytest.approx(1.0)
    expected = np.array([phi ** (2 * j) for j in range(7)])
    np.testing.assert_allclose(corr[:, 0], expected, atol=0.02)
    tau = fit_time_constant(np.array([math.exp(-j * dt_s / 0.03) for j in range(21)]), dt_s)
    assert tau == pytest.approx(0.03, rel=0.02)  # the search grid is 1.6 % apart
    assert fit_time_constant(corr[:, 0], dt_s) == pytest.approx(-dt_s / math.log(phi**2), rel=0.1)


def test_a_lag_longer_than_every_episode_is_an_error_and_short_episodes_are_skipped() -> None:
    rng = np.random.default_rng(1)
    long, short = _ar1(0.5, 5000, rng), _ar1(0.5, 5, rng)
    corr = residual_autocorrelation([long, short], step_ticks=3, horizon_steps=4)
    np.testing.assert_allclose(corr, residual_autocorrelation([long], 3, 4), atol=0.05)
    with pytest.raises(ValueError, match=r"longer than 6 ticks \(lag 2\)"):
        residual_autocorrelation([short], step_ticks=3, horizon_steps=4)


def test_trust_region_is_p99_and_twice_it() -> None:
    z = np.arange(1, 10_001, dtype=np.float64)  # p99 = 9900.01
    full, zero = trust_region(z)
    assert full == pytest.approx(np.percentile(z, 99.0)) and zero == pytest.approx(2.0 * full)


def test_max_feature_z_is_feature_z_per_sample() -> None:
    ckpt = random_checkpoint(sharing="mirror")
    rng = np.random.default_rng(2)
    ckpt.arrays["feat_std"] = rng.uniform(0.5, 2.0, ckpt.arrays["feat_std"].shape).astype(
        np.float32
    )
    inf = CrdInference(ckpt, dtype=np.float64)
    feats = rng.normal(size=(50, 4, N_FEATURES))
    z = max_feature_z(inf, feats)
    assert z.shape == (50,)
    np.testing.assert_allclose(z, [inf.feature_z(f) for f in feats], rtol=1e-12)


def _stored(tmp_path: Path, mpc: object | None) -> Path:
    """An untrained checkpoint whose stored metadata has ``mpc`` as given (JSON), unless None."""
    path = tmp_path / "m.npz"
    save_checkpoint(path, random_checkpoint())
    if mpc is not None:
        with np.load(path) as z:
            arrays = {k: z[k] for k in z.files}
        doc = json.loads(arrays["__meta__"].tobytes()) | {"mpc": mpc}
        arrays["__meta__"] = np.frombuffer(json.dumps(doc).encode(), dtype=np.uint8)
        np.savez(path, **arrays)
    return path


FROM = ["mpc.crd.trust_z=checkpoint", "mpc.crd.residual_time_constant_s=checkpoint"]


def test_the_mpc_takes_trust_region_and_memory_from_the_checkpoint(tmp_path: Path) -> None:
    path = _stored(tmp_path, {"trust_z": [3.0, 6.0], "residual_time_constant_s": 0.007})
    cfg = load_stack([f"crd.checkpoint={path}", "mpc.mode=crd", *FROM])
    assert cfg.mpc.crd.from_checkpoint
    with pytest.raises(RuntimeError, match="not resolved"):
        cfg.mpc.crd.trust(1.0)
    with pytest.raises(RuntimeError, match="not resolved"):
        _ = cfg.mpc.crd.residual_tau_s
    resolved = resolve_from_checkpoint(cfg).mpc.crd
    assert resolved.trust_z == (3.0, 6.0) and resolved.residual_tau_s == 0.007
    assert resolved.trust(4.5) == 0.5 and not resolved.from_checkpoint
    assert build_loop(cfg).cfg.mpc.crd == resolved
    # only the settings that name the checkpoint are taken from it
    tau = "mpc.crd.residual_time_constant_s=0.011"
    one = load_stack([f"crd.checkpoint={path}", "mpc.crd.trust_z=checkpoint", tau])
    assert resolve_from_checkpoint(one).mpc.crd.residual_tau_s == 0.011
    absent = f"crd.checkpoint={tmp_path / 'absent.npz'}"
    explicit = load_stack([absent, "mpc.crd.trust_z=[1.0, 2.0]", tau])
    assert resolve_from_checkpoint(explicit) is explicit  # numbers: the file is not read


@pytest.mark.parametrize(
    ("mpc", "match"),
    [
        (None, "no MPC calibration"),
        ({"trust_z": [6.0, 3.0], "residual_time_constant_s": 0.007}, "bad MPC calibration"),
        ({"trust_z": [3.0, 6.0], "residual_time_constant_s": -1.0}, "bad MPC calibration"),
        ({"residual_time_constant_s": 0.007}, r"missing required field `trust_z` - at `\$\.mpc`"),
    ],
)
def test_a_checkpoint_without_a_valid_calibration_is_a_clear_error(
    tmp_path: Path, mpc: object | None, match: str
) -> None:
    cfg = load_stack([f"crd.checkpoint={_stored(tmp_path, mpc)}", *FROM])
    with pytest.raises(CheckpointError, match=match):
        resolve_from_checkpoint(cfg)


def test_a_missing_checkpoint_is_a_clear_error(tmp_path: Path) -> None:
    cfg = load_stack([f"crd.checkpoint={tmp_path / 'absent.npz'}", *FROM])
    with pytest.raises(CheckpointError, match="does not exist"):
        resolve_from_checkpoint(cfg)
