"""The CRD trust region: the inputs' z-score against the training split, and how the MPC uses it."""

from __future__ import annotations

import msgspec
import numpy as np
import pytest

from services.crd.infer import CrdInference
from services.mpc.service import build_loop
from shared.config import load_stack
from shared.config.mpc import MpcCrdConfig
from shared.crd_checkpoint import Checkpoint, random_checkpoint
from shared.features import FEATURE_NAMES, MIRROR_SIGNS, N_FEATURES
from shared.messages import CrdPrediction
from tests.unit.crd_helpers import crd_prediction
from tests.unit.services.mpc.test_loop import one, state

ROLL = FEATURE_NAMES.index("roll")


def _checkpoint(sharing: str) -> Checkpoint:
    """An untrained checkpoint with random input normalisation statistics."""
    ckpt = random_checkpoint(sharing=sharing)
    rng = np.random.default_rng(1)
    s = ckpt.arrays["feat_mean"].shape[0]
    ckpt.arrays["feat_mean"] = rng.normal(size=(s, N_FEATURES)).astype(np.float32)
    ckpt.arrays["feat_std"] = rng.uniform(0.5, 2.0, (s, N_FEATURES)).astype(np.float32)
    return ckpt


# leg (FL, FR, RL, RR) -> its subnet, and whether its features are mirrored into a left twin
SUBNET = {"shared": (0, 0, 0, 0), "mirror": (0, 0, 1, 1), "separate": (0, 1, 2, 3)}
MIRRORED = {"shared": True, "mirror": True, "separate": False}


@pytest.mark.parametrize("sharing", ["shared", "mirror", "separate"])
def test_feature_z_is_the_largest_z_score_of_the_mirrored_features(sharing: str) -> None:
    ckpt = _checkpoint(sharing)
    inf = CrdInference(ckpt)
    ckpt_mean = np.asarray(ckpt.arrays["feat_mean"], dtype=np.float64)
    ckpt_std = np.asarray(ckpt.arrays["feat_std"], dtype=np.float64)
    mean = np.stack([ckpt_mean[k] for k in SUBNET[sharing]])
    std = np.stack([ckpt_std[k] for k in SUBNET[sharing]])
    sign = np.ones((4, N_FEATURES))
    if MIRRORED[sharing]:
        sign[[1, 3]] = MIRROR_SIGNS  # FR, RR are right legs
    on_mean = mean * sign  # raw features whose (mirrored) values sit on their subnet's means
    assert inf.feature_z(on_mean) == pytest.approx(0.0, abs=1e-5)
    moved = on_mean.copy()
    moved[1, ROLL] += 3.0 * std[1, ROLL] * sign[1, ROLL]  # FR, 3 sd up in its subnet's frame
    assert inf.feature_z(moved) == pytest.approx(3.0, rel=1e-5)
    moved[3, 0] -= 5.0 * std[3, 0] * sign[3, 0]  # the largest over legs and features
    assert inf.feature_z(moved) == pytest.approx(5.0, rel=1e-5)
    scores = inf.feature_z_scores(moved)
    assert scores[3, 0] == pytest.approx(-5.0, rel=1e-5) and scores[1, ROLL] == pytest.approx(3.0)
    assert ckpt_mean.shape[0] == len(set(SUBNET[sharing]))


def test_trust_weight_is_whole_then_linear_then_zero() -> None:
    cfg = MpcCrdConfig(trust_z=(4.0, 8.0))
    assert [cfg.trust(z) for z in (0.0, 4.0, 6.0, 8.0, 50.0)] == [1.0, 1.0, 0.5, 0.0, 0.0]
    assert MpcCrdConfig().trust(1e9) == 1.0  # no trust region: always trusted
    with pytest.raises(ValueError, match="trust_z"):
        MpcCrdConfig(trust_z=(8.0, 4.0))


def _answer(z: float, trust_z: str = "[4.0, 8.0]") -> tuple[tuple[float, ...], str, str]:
    loop = build_loop(load_stack(["mpc.mode=crd", f"mpc.crd.trust_z={trust_z}"]))
    # a strong roll residual the MPC acts on
    loop.on_crd(crd_prediction(5, residual=(30.0, 0.0, 0.0), feature_z_max=z))
    thrust, diag = one(loop.on_state(state(5), 0.0))
    return thrust.thrust_n, diag.mode_used, diag.fallback_reason


def test_the_mpc_fades_the_residual_out_beyond_the_trust_region() -> None:
    inside, mode, _ = _answer(1.0)
    assert mode == "crd"
    half, mode, _ = _answer(6.0)
    assert mode == "crd"
    outside, mode, reason = _answer(9.0)
    assert mode == "nominal" and "outside the training data" in reason
    # the nominal model's problem, with the crd mode's own weights
    r = load_stack().mpc.for_mode("crd").weights.thrust
    nominal_cfg = load_stack(["mpc.mode=nominal", f"mpc.weights.thrust={r}"])
    nominal = one(build_loop(nominal_cfg).on_state(state(5), 0.0))[0]
    assert outside == nominal.thrust_n
    assert inside != nominal.thrust_n
    # halfway: between the whole residual's answer and the nominal one, on every prop
    for a, h, n in zip(inside, half, outside, strict=True):
        assert min(a, n) - 1e-9 <= h <= max(a, n) + 1e-9
    assert half not in (inside, outside)
    untrusted, mode, _ = _answer(9.0, trust_z="null")  # off: the same z is used whole
    assert mode == "crd" and untrusted == inside


def test_old_predictions_without_the_field_decode_as_not_computed() -> None:
    raw = msgspec.json.encode(crd_prediction(3, feature_z_max=2.5))
    legacy = msgspec.json.decode(raw.replace(b',"feature_z_max":2.5', b""), type=CrdPrediction)
    assert legacy.feature_z_max == 0.0
