"""``eval feature-range``: a checkpoint's training feature z-scores and the trust region."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from services.crd.infer import CrdInference
from shared.crd_checkpoint import random_checkpoint, save_checkpoint
from shared.features import FEATURE_NAMES, N_FEATURES
from tests.unit.thrustwalk.experiments.episodes import episode
from thrustwalk.cli.main import main
from thrustwalk.experiments.feature_range import feature_range, report_lines
from thrustwalk.learn.calibrate import Z_PERCENTILES


def test_percentiles_top_features_and_trust_region_of_the_training_split() -> None:
    inf = CrdInference(random_checkpoint(), dtype=np.float64)  # mean 0, std 1: |z| = |feature|
    rng = np.random.default_rng(0)
    feats = rng.uniform(-1.0, 1.0, size=(1000, 4, N_FEATURES))
    slot = FEATURE_NAMES.index("roll")
    feats[::50, 2, slot] = 5.0 + np.arange(20)  # 20 samples (2 %) far out, on one leg's roll
    held_out = np.full((10, 4, N_FEATURES), 100.0)
    eps = [episode("train_a", features=feats[:600]), episode("train_b", features=feats[600:])]
    eps.append(episode("test_a", features=held_out))
    res = feature_range(inf, eps, {"train_a", "train_b", "train_c"}, "m")
    z = np.abs(feats).max(axis=(1, 2))
    assert (res.samples, res.episodes_found, res.episodes_in_split) == (1000, 2, 3)
    assert res.percentiles == {q: pytest.approx(np.percentile(z, q)) for q in Z_PERCENTILES}
    assert res.percentiles[100.0] == 24.0  # the held-out episode's 100 is not counted
    p99 = np.percentile(z, 99.0)
    assert res.trust_z == pytest.approx((p99, 2.0 * p99))
    assert res.top_features == [("roll", 10)]  # above p99: the 10 largest of the 20
    lines = report_lines(res)
    assert lines[0] == "1000 samples from 2 of the 3 training episodes (m)"
    assert lines[-2] == "  max-z feature above p99: roll 10"
    assert lines[-1] == f"trust_z: [{p99:.2f}, {2 * p99:.2f}]"
    with pytest.raises(ValueError, match="none of the 1 training episodes"):
        feature_range(inf, eps, {"train_c"}, "m")


def test_a_checkpoint_without_a_training_split_is_a_clear_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "m.npz"
    save_checkpoint(path, random_checkpoint())
    (tmp_path / "data").mkdir()
    assert main(["eval", "feature-range", str(path), str(tmp_path / "data")]) == 2
    assert "records no training split" in capsys.readouterr().err
