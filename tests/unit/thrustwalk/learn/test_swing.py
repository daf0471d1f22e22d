"""The swing penalty and the offline thrust sensitivity measure the derivative the MPC uses.

Both are finite differences over a thrust step δ; at a small δ they must equal the forward-mode
∂ω̇_res/∂f_i of :meth:`CrdInference.thrust_jacobian`, column by column, for the legs the labels
put in the air (the penalty) or in each group (the offline metric).
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from services.crd.infer import CrdInference
from shared.crd_checkpoint import Checkpoint
from shared.crd_meta import NetSpec, NetworkMeta
from shared.features import N_FEATURES
from thrustwalk.learn.dataset import Samples
from thrustwalk.learn.epochs import _raised_thrust
from thrustwalk.learn.loss import swing_jacobian_loss
from thrustwalk.learn.network import CrdNetwork, network_arrays
from thrustwalk.learn.residual_error import thrust_sensitivity

N = 40


def _model() -> tuple[CrdNetwork, CrdInference]:
    rng = np.random.default_rng(3)
    net = CrdNetwork(
        hidden=(16, 16),
        sharing="shared",
        feat_mean=rng.normal(size=(1, N_FEATURES)),
        feat_std=rng.uniform(0.5, 2.0, (1, N_FEATURES)),
        seed=3,
    ).double()
    meta = NetworkMeta(model_id="test", net=NetSpec(hidden=(16, 16), sharing="shared"))
    ckpt = Checkpoint(network_arrays(net), meta)
    ckpt.arrays = {k: v.astype(np.float64) for k, v in ckpt.arrays.items()}
    return net, CrdInference(ckpt, dtype=np.float64)


def _samples() -> Samples:
    rng = np.random.default_rng(0)
    inertia_inv = np.linalg.inv(np.diag([0.06, 0.2, 0.22]))
    return Samples(
        tick=np.arange(N, dtype=np.int64),
        t_s=np.zeros(N),
        features=rng.normal(size=(N, 4, N_FEATURES)),
        lever_m=rng.normal(0.0, 0.3, (N, 4, 3)),
        inertia_inv=np.broadcast_to(inertia_inv, (N, 3, 3)).copy(),
        ang_acc_true=np.zeros((N, 3)),
        ang_acc_nominal=np.zeros((N, 3)),
        contact=(rng.uniform(size=(N, 4)) > 0.5).astype(np.float64),
        force_body_n=None,
    )


def _jacobians(inf: CrdInference, s: Samples) -> np.ndarray:
    """(N, 4, 3): per sample, leg i's column of ∂ω̇_res/∂f."""
    return np.stack(
        [inf.thrust_jacobian(s.features[k], s.lever_m[k], s.inertia_inv[k]).T for k in range(N)]
    )


def test_offline_sensitivity_is_the_rms_of_the_jacobian_columns() -> None:
    _, inf = _model()
    s = _samples()
    assert s.contact is not None
    jac = _jacobians(inf, s)
    got = thrust_sensitivity(inf, s, delta_n=1e-6)
    assert got is not None
    down = s.contact > 0.5
    for key, mask in (("in_contact", down), ("out_of_contact", ~down)):
        expected = np.sqrt(np.mean(jac[mask] ** 2, axis=0))
        np.testing.assert_allclose(got[key], expected, rtol=1e-4)


def test_offline_sensitivity_needs_labels() -> None:
    _, inf = _model()
    s = _samples()
    s.contact = None
    assert thrust_sensitivity(inf, s) is None


def test_training_penalty_is_the_swinging_legs_jacobian_squared() -> None:
    net, inf = _model()
    s = _samples()
    assert s.contact is not None
    delta, sigma = 1e-6, np.array([17.0, 11.0, 5.0])
    t = {k: torch.as_tensor(getattr(s, k)) for k in ("features", "lever_m", "inertia_inv")}
    with torch.no_grad():
        base = net(t["features"], t["lever_m"], t["inertia_inv"])
        raised = net(_raised_thrust(t["features"], delta), t["lever_m"], t["inertia_inv"])
    penalty = swing_jacobian_loss(
        base.leg_residual_rad_s2,
        raised.leg_residual_rad_s2,
        torch.as_tensor(s.contact),
        torch.as_tensor(sigma),
    )
    jac = _jacobians(inf, s) / sigma
    expected = np.mean(np.sum(np.sum(jac**2, axis=-1) * (1.0 - s.contact), axis=-1))
    assert float(penalty) / delta**2 == pytest.approx(expected, rel=1e-4)
    # the per-leg shares are the residual's parts
    torch.testing.assert_close(base.leg_residual_rad_s2.sum(dim=1), base.residual_rad_s2)
