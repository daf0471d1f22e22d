"""The held-out evaluation as the checkpoint stores it."""

from __future__ import annotations

import msgspec
import numpy as np

from services.crd.infer import CrdInference
from shared.crd_checkpoint import random_checkpoint
from shared.crd_meta import EvalMetrics, as_document
from tests.unit.crd_helpers import synthetic_samples
from thrustwalk.learn.residual_error import evaluate


def test_the_evaluation_is_stored_key_for_key() -> None:
    """finish_checkpoint stores ``evaluate``'s result as an EvalMetrics: every key it has
    (decoding would drop one the struct lacks), with its value."""
    inf = CrdInference(random_checkpoint(seed=1), dtype=np.float64)
    out = evaluate(inf, synthetic_samples(200, seed=0), mpc_every=5)
    optional = {"rmse_oracle_forces_rad_s2", "force_rmse_n", "thrust_sensitivity_rad_s2_per_n"}
    assert {*optional, "contact_accuracy_per_leg", "mpc_ticks"} <= set(out)
    assert as_document(msgspec.convert(out, EvalMetrics)) == out
