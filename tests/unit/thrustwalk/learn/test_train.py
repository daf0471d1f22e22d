"""Training: the frozen contact head does not change, the same seed gives the same weights,
and the physics-informed loss recovers a known force law through the residual alone."""

from __future__ import annotations

import msgspec
import numpy as np
import pytest
import torch

from shared.config.crd import CrdNetConfig, CrdTrainConfig
from shared.crd_layout import sharing_layout
from shared.features import FEATURE_SLOTS
from tests.unit.crd_helpers import synthetic_samples
from thrustwalk.learn.dataset import Samples
from thrustwalk.learn.epochs import (
    TrainResult,
    _ema_update,
    _evaluate,
    target_scale,
    to_tensors,
    train_network,
)
from thrustwalk.learn.network import CrdNetwork

NET = CrdNetConfig(hidden=(32, 64))  # the properties under test do not depend on width
QUICK = CrdTrainConfig(max_epochs=2, batch_size=256, patience=5)


def _params(net: CrdNetwork, prefix: str) -> dict[str, torch.Tensor]:
    return {k: v.detach().clone() for k, v in net.named_parameters() if k.startswith(prefix)}


def _pretrained() -> CrdNetwork:
    """A network trained on labelled synthetic data: what fine-tuning starts from."""
    pre, _ = train_network(
        synthetic_samples(600, 0),
        synthetic_samples(200, 1),
        cfg=QUICK,
        net_cfg=NET,
        force_scale_n=16.0,
    )
    return pre.net


def _fine_tuned(init: CrdNetwork, frozen_trunk_layers: int = 0) -> TrainResult:
    """``init`` fine-tuned on unlabelled data with the contact head frozen."""
    tuned, _ = train_network(
        synthetic_samples(600, 2, labels=False),
        synthetic_samples(200, 3, labels=False),
        cfg=msgspec.structs.replace(QUICK, max_epochs=3, frozen_trunk_layers=frozen_trunk_layers),
        net_cfg=NET,
        force_scale_n=16.0,
        init=init,
        freeze_contact=True,
    )
    assert tuned.best_epoch > 0, "fine-tuning never improved on validation: nothing to compare"
    return tuned


def test_frozen_contact_head_does_not_change_but_the_trunk_does() -> None:
    pre = _pretrained()
    head0, trunk0 = _params(pre, "contact_head"), _params(pre, "trunk")
    tuned = _fine_tuned(pre)
    for k, v in _params(tuned.net, "contact_head").items():
        assert torch.equal(v, head0[k]), k
    assert any(not torch.equal(v, trunk0[k]) for k, v in _params(tuned.net, "trunk").items())
    assert all(not p.requires_grad for p in tuned.net.contact_head.parameters())


def test_frozen_trunk_layers_keep_their_weights_and_the_rest_learns() -> None:
    pre = _pretrained()
    before = _params(pre, "")
    after = _params(_fine_tuned(pre, frozen_trunk_layers=1).net, "")
    frozen = [k for k in after if k.startswith("trunk.0.")]
    assert frozen and all(torch.equal(after[k], before[k]) for k in frozen)
    assert any(not torch.equal(after[k], before[k]) for k in after if k.startswith("trunk.1."))
    assert any(not torch.equal(after[k], before[k]) for k in after if k.startswith("force_head"))


def test_frozen_trunk_layers_need_a_trained_model() -> None:
    data = synthetic_samples(100, 0)
    cfg = msgspec.structs.replace(QUICK, frozen_trunk_layers=1)
    with pytest.raises(ValueError, match="--init"):
        train_network(data, data, cfg=cfg, net_cfg=NET, force_scale_n=16.0)


def test_unlabelled_data_needs_freeze_contact() -> None:
    data = synthetic_samples(100, 0, labels=False)
    with pytest.raises(ValueError, match="--freeze-contact"):
        train_network(data, data, cfg=QUICK, net_cfg=NET, force_scale_n=16.0)


def test_same_seed_same_weights() -> None:
    runs = [
        train_network(
            synthetic_samples(400, 0),
            synthetic_samples(100, 1),
            cfg=QUICK,
            net_cfg=NET,
            force_scale_n=16.0,
        )[0].net
        for _ in range(2)
    ]
    for (k, a), (_, b) in zip(
        runs[0].state_dict().items(), runs[1].state_dict().items(), strict=True
    ):
        assert torch.equal(a, b), k


def test_learns_the_residual_and_the_contacts() -> None:
    """Targets made by a known force law through I⁻¹ Σ C d × F: the loss must drop well."""
    cfg = CrdTrainConfig(max_epochs=40, batch_size=128, patience=40, lr=3e-3, alpha=0.2)
    result, scale = train_network(
        synthetic_samples(1500, 0),
        synthetic_samples(300, 1),
        cfg=cfg,
        net_cfg=CrdNetConfig(hidden=(64, 64)),
        force_scale_n=16.0,
    )
    first, best = result.history[0], min(r["val_grf"] for r in result.history)
    assert best < 0.2 * 3.0  # a zero predictor scores 3 (three axes at unit scale)
    assert best < 0.5 * first["val_grf"]
    assert min(r["val_contact"] for r in result.history) < 0.3  # BCE of chance is 0.69
    assert np.all(scale > 0)


def test_ema_update_is_a_convex_step_toward_the_raw_weights() -> None:
    raw, average = CrdNetwork(hidden=(8,), seed=0), CrdNetwork(hidden=(8,), seed=1)
    before = {k: v.detach().clone() for k, v in average.named_parameters()}
    _ema_update(average, raw, 0.9)
    for k, p in raw.named_parameters():
        expected = 0.9 * before[k] + 0.1 * p.detach()
        assert torch.allclose(dict(average.named_parameters())[k], expected, atol=1e-7), k


def test_with_ema_the_kept_weights_are_the_average_not_the_last_step() -> None:
    data = synthetic_samples(600, 0), synthetic_samples(200, 1)
    cfg = msgspec.structs.replace(QUICK, patience=50, max_epochs=3)
    raw, _ = train_network(*data, cfg=cfg, net_cfg=NET, force_scale_n=16.0)
    avg, _ = train_network(
        *data, cfg=msgspec.structs.replace(cfg, ema_decay=0.99), net_cfg=NET, force_scale_n=16.0
    )
    # same seed, same batches: only the averaging differs
    assert any(
        not torch.equal(a, b)
        for a, b in zip(raw.net.parameters(), avg.net.parameters(), strict=True)
    )
    assert len(avg.history) == len(raw.history)
    assert avg.history[-1]["train_total"] == pytest.approx(raw.history[-1]["train_total"])


def test_keep_last_saves_the_end_of_the_schedule_not_the_best_val_epoch() -> None:
    data = synthetic_samples(600, 0), synthetic_samples(200, 1)
    # a learning rate this high makes val worse at epoch 2, so patience 1 stops best_val there
    cfg = msgspec.structs.replace(QUICK, patience=1, max_epochs=4, lr=0.1, ema_decay=0.99)
    best, _ = train_network(*data, cfg=cfg, net_cfg=NET, force_scale_n=16.0)
    assert best.stopped_early and best.best_epoch < 4, "the case does not tell the modes apart"
    cfg = msgspec.structs.replace(cfg, keep="last")
    last, scale = train_network(*data, cfg=cfg, net_cfg=NET, force_scale_n=16.0)
    assert len(last.history) == 4 and not last.stopped_early
    assert last.best_epoch == 4
    assert last.best_val == last.history[-1]["val_total"]
    # the kept weights are the ones that final val loss was measured on
    va = to_tensors(data[1])
    again = _evaluate(last.net, va, torch.as_tensor(scale, dtype=torch.float32), cfg, True)
    assert again["total"] == pytest.approx(last.best_val, rel=1e-6)


def test_common_target_scale_is_one_rms_over_the_axes() -> None:
    """``common`` weighs the axes as the paper's plain squared norm: one divisor for all three."""
    rng = np.random.default_rng(0)
    target = rng.normal(size=(4000, 3)) * np.array([17.0, 11.0, 5.0])
    per_axis = target_scale(target)
    common = target_scale(target, "common")
    np.testing.assert_allclose(per_axis, [17.0, 11.0, 5.0], rtol=0.05)
    np.testing.assert_allclose(common, np.sqrt(np.mean(per_axis**2)), rtol=1e-12)
    # a zero predictor scores 3 either way (α keeps its meaning)
    for scale in (per_axis, common):
        assert np.mean(np.sum((target / scale) ** 2, axis=1)) == pytest.approx(3.0)


def _thrust_law_samples(n: int, seed: int) -> Samples:
    """:func:`synthetic_samples` whose vertical force also falls 2 N per unit of the leg's
    thrust feature: the stance legs show a thrust dependence, the swinging ones none."""
    s = synthetic_samples(n, seed)
    assert s.contact is not None
    layout = sharing_layout("shared")
    thrust = (s.features * layout.input_signs())[..., FEATURE_SLOTS["thrust"][0]][..., 0]
    extra = np.zeros((n, 4, 3))
    extra[..., 2] = -2.0 * thrust
    torque = np.cross(s.lever_m, extra * layout.force_signs() * s.contact[..., None]).sum(1)
    s.ang_acc_true = s.ang_acc_true + np.einsum("nij,nj->ni", s.inertia_inv, torque)
    return s


def test_swing_penalty_flattens_the_swinging_legs_thrust_sensitivity() -> None:
    """With β the network learns that a leg in the air does not answer its own thrust, which
    the data alone leaves to the shared weights (the stance legs do answer it)."""
    train, val = _thrust_law_samples(1500, 0), _thrust_law_samples(300, 1)
    cfg = CrdTrainConfig(max_epochs=30, batch_size=128, patience=30, lr=3e-3, alpha=0.2)
    measure = msgspec.structs.replace(cfg, swing_jacobian_weight=1.0)
    swing = {}
    for beta in (0.0, 10.0):
        result, scale = train_network(
            train,
            val,
            cfg=msgspec.structs.replace(cfg, swing_jacobian_weight=beta),
            net_cfg=CrdNetConfig(hidden=(64, 64)),
            force_scale_n=16.0,
        )
        sigma = torch.as_tensor(scale, dtype=torch.float32)
        terms = _evaluate(result.net, to_tensors(val), sigma, measure, True)
        swing[beta] = terms["swing"]
        assert terms["grf"] < 0.1 * 3.0, "the force law itself must still be learned"
    assert swing[10.0] < 0.2 * swing[0.0], swing
