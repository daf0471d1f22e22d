"""The stacked pass (all members, prediction and thrust Jacobian at once) against the
per-member path it replaced (tests/unit/services/crd/reference.py).

Bit for bit: force, contact, residual and feature_z, what the lockstep evals consume; the
Jacobian also, in float32 (the service's dtype) on the machines checked, so it is compared to
within float32 rounding only (4e-6 of its largest entry) where another BLAS may round the
tangent's products differently. ``recorded.npz`` holds the outputs of that path on states of an
in-process trot and cat, made before the stacked pass existed.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import msgspec
import numpy as np
import pytest

from services.crd.core import CrdPredictor
from services.crd.model import CrdEnsemble, open_inference
from shared.crd_checkpoint import (
    Checkpoint,
    load_checkpoint,
    random_checkpoint,
    resolve_checkpoint_path,
)
from shared.messages import CrdPrediction, RobotState
from tests.unit.crd_helpers import random_state, robot, stack
from tests.unit.services.crd.reference import (
    OUTPUTS,
    RECORDED,
    Reference,
    recorded_states,
    run_chain,
)

JAC_RTOL = 4e-6  # of the Jacobian's largest |entry|: float32 rounding of the tangent


def _shipped() -> Checkpoint:
    cfg = stack()
    return load_checkpoint(resolve_checkpoint_path(cfg.crd.checkpoint, Path(cfg.configs_dir)))


def _outputs(pred: CrdPrediction) -> dict[str, Any]:
    return {
        "force_body_n": np.asarray(pred.force_body_n),
        "contact_prob": np.asarray(pred.contact_prob),
        "residual_ang_acc_rad_s2": np.asarray(pred.residual_ang_acc_rad_s2),
        "jacobian": np.asarray(pred.residual_thrust_jacobian),
        "feature_z": np.asarray(pred.feature_z_max),
    }


def _assert_same(got: dict[str, Any], want: dict[str, Any], *, jac_exact: bool) -> None:
    for name in OUTPUTS:
        if name == "jacobian" and not jac_exact:
            scale = float(np.abs(want[name]).max())
            np.testing.assert_allclose(got[name], want[name], rtol=0, atol=JAC_RTOL * scale)
        else:  # the same bits (tobytes: a -0.0 for a 0.0 would count too)
            assert got[name].tobytes() == want[name].tobytes(), name


def _compare(ckpt: Checkpoint, states: list[RobotState], dtype: Any = np.float32) -> None:
    model, params = robot()
    core = CrdPredictor(model, params, open_inference(ckpt, dtype=dtype))
    ref = Reference.of(ckpt, dtype=dtype)
    for state in states:
        want = ref.of_state(state, model, params)
        _assert_same(_outputs(core.predict(state)), want, jac_exact=False)


def test_recorded_states_give_the_recorded_outputs() -> None:
    """The shipped ensemble on trot and cat states: today's outputs, bit for bit."""
    ckpt = _shipped()
    with np.load(RECORDED) as data:
        assert str(data["model_id"]) == ckpt.model_id, "models/ changed: rerun reference.py"
        recorded = {name: data[name] for name in OUTPUTS}
    model, params = robot()
    core = CrdPredictor(model, params, open_inference(ckpt))
    for k, state in enumerate(recorded_states()):
        want = {name: recorded[name][k] for name in OUTPUTS}
        _assert_same(_outputs(core.predict(state)), want, jac_exact=False)


def test_the_shipped_ensemble_equals_the_per_member_path_on_random_states() -> None:
    rng = np.random.default_rng(11)
    _compare(_shipped(), [random_state(rng, tick=5 * k) for k in range(40)])


@pytest.mark.parametrize("sharing", ["shared", "mirror", "separate"])
def test_every_sharing_mode_single_and_ensemble(sharing: str) -> None:
    rng = np.random.default_rng(12)
    states = [random_state(rng, tick=k) for k in range(15)]
    one = _member(random_checkpoint(sharing=sharing, seed=1), 0)
    _compare(one, states)
    _compare(_ensemble(_member(one, 1), _member(one, 2), _member(one, 3)), states)


def test_float64_gives_the_same_predictions() -> None:
    rng = np.random.default_rng(13)
    _compare(_shipped(), [random_state(rng, tick=k) for k in range(10)], dtype=np.float64)


def test_members_of_different_architectures_are_averaged_one_by_one() -> None:
    a = _member(random_checkpoint(seed=4), 4)
    b = _member(random_checkpoint((32, 64), "mirror", seed=5), 5)
    ens = open_inference(_ensemble(a, b))
    assert isinstance(ens, CrdEnsemble) and ens._stacked is None
    rng = np.random.default_rng(14)
    _compare(_ensemble(a, b), [random_state(rng, tick=k) for k in range(5)])


def test_a_leg_without_contact_reports_the_members_plain_mean_force() -> None:
    """Mean C below 1e-9 (leg FL here): F is the plain mean, as the per-member path had it."""
    members = []
    for seed in (6, 7):
        m = _member(random_checkpoint(sharing="separate", seed=seed), seed)
        m.arrays["contact_head.bias"] = m.arrays["contact_head.bias"].copy()
        m.arrays["contact_head.bias"][0] = -60.0
        members.append(m)
    rng = np.random.default_rng(16)
    states = [random_state(rng, tick=k) for k in range(5)]
    _compare(_ensemble(*members), states)
    model, params = robot()
    pred = CrdPredictor(model, params, open_inference(_ensemble(*members))).predict(states[0])
    assert pred.contact_prob[0] < 1e-9 < min(pred.contact_prob[1:])


def test_without_the_jacobian_the_prediction_is_the_same() -> None:
    model, params = robot()
    ckpt = _shipped()
    with_jac = CrdPredictor(model, params, open_inference(ckpt))
    without = CrdPredictor(model, params, open_inference(ckpt), jacobian=False)
    rng = np.random.default_rng(15)
    for k in range(10):
        state = random_state(rng, tick=k)
        a, b = _outputs(with_jac.predict(state)), _outputs(without.predict(state))
        for name in ("force_body_n", "contact_prob", "residual_ang_acc_rad_s2", "feature_z"):
            assert a[name].tobytes() == b[name].tobytes()
        assert not b["jacobian"].any()


def test_a_short_in_process_trot_gives_todays_outputs() -> None:
    """The states the stack produces now (not only the recorded ones)."""
    _compare(_shipped(), run_chain("trot", 0.3))


def _member(ckpt: Checkpoint, seed: int) -> Checkpoint:
    """``ckpt`` with its weights moved and a normalisation drawn by ``seed``."""
    rng = np.random.default_rng(seed)
    arrays = {
        k: (v + rng.normal(0, 0.05, v.shape).astype(v.dtype)) if ".weight" in k else v
        for k, v in ckpt.arrays.items()
    }
    shape = arrays["feat_mean"].shape
    arrays["feat_mean"] = rng.normal(0, 0.3, shape).astype(np.float32)
    arrays["feat_std"] = rng.uniform(0.5, 2.0, shape).astype(np.float32)
    return Checkpoint(
        arrays, msgspec.structs.replace(ckpt.meta, model_id=f"{ckpt.model_id}-m{seed}")
    )


def _ensemble(*members: Checkpoint) -> Checkpoint:
    ids = tuple(m.model_id for m in members)
    meta = msgspec.structs.replace(_shipped().meta, model_id=f"ens{len(members)}", member_ids=ids)
    return Checkpoint({}, meta, members)
