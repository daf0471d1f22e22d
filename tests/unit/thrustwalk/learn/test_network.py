"""The CRD network: numpy port == torch, mirror equivariance, checkpoint round trip and errors."""

from __future__ import annotations

import json
from pathlib import Path

import msgspec
import numpy as np
import pytest
import torch

from services.crd.infer import CrdInference
from shared.config.crd import Sharing
from shared.crd_checkpoint import (
    Checkpoint,
    CheckpointError,
    load_checkpoint,
    random_checkpoint,
    save_checkpoint,
)
from shared.crd_layout import sharing_layout
from shared.crd_meta import NetSpec, NetworkMeta
from shared.features import FORCE_MIRROR_SIGNS, MIRROR_SIGNS, N_FEATURES
from thrustwalk.learn.network import (
    CrdNetwork,
    CrdOutput,
    network_arrays,
    network_from_checkpoint,
)

MODES: tuple[Sharing, ...] = ("shared", "mirror", "separate")


def _net(sharing: Sharing, seed: int = 1) -> CrdNetwork:
    rng = np.random.default_rng(seed)
    s = sharing_layout(sharing).n_subnets
    return CrdNetwork(
        sharing=sharing,
        feat_mean=rng.normal(size=(s, N_FEATURES)),
        feat_std=rng.uniform(0.5, 2.0, (s, N_FEATURES)),
        force_scale_n=16.0,
        seed=seed,
    )


def _ckpt(net: CrdNetwork) -> Checkpoint:
    meta = NetworkMeta(model_id="test", net=NetSpec(hidden=net.hidden, sharing=net.sharing))
    return Checkpoint(network_arrays(net), meta)


def _inputs(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    inertia_inv = np.linalg.inv(np.diag([0.06, 0.2, 0.22]) + 0.01)
    return (
        rng.normal(size=(n, 4, N_FEATURES)),
        rng.normal(0.0, 0.3, (n, 4, 3)),
        np.broadcast_to(inertia_inv, (n, 3, 3)).copy(),
    )


def _torch(
    net: CrdNetwork, x: np.ndarray, d: np.ndarray, i: np.ndarray, dtype: torch.dtype
) -> CrdOutput:
    net = net.to(dtype)
    with torch.no_grad():
        out: CrdOutput = net(*(torch.as_tensor(a, dtype=dtype) for a in (x, d, i)))
    return out


@pytest.mark.parametrize("sharing", MODES)
def test_numpy_equals_torch_float32_within_1e5(sharing: Sharing) -> None:
    net = _net(sharing)
    x, d, i = _inputs(16)
    ref = _torch(net, x, d, i, torch.float32)
    inf = CrdInference(_ckpt(net))
    for k in range(16):
        p = inf.predict(x[k], d[k], i[k])
        for got, want in (
            (p.force_body_n, ref.force_body_n[k].numpy().ravel()),
            (p.contact_prob, ref.contact_prob[k].numpy()),
            (p.residual_rad_s2, ref.residual_rad_s2[k].numpy()),
        ):
            np.testing.assert_allclose(np.asarray(got), want, rtol=1e-5, atol=1e-5)
    _, _, residual = inf.residual_batch(x, d, i)
    np.testing.assert_allclose(residual, ref.residual_rad_s2.numpy(), rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize("sharing", MODES)
def test_numpy_float64_equals_torch_float64(sharing: Sharing) -> None:
    net = _net(sharing).double()
    x, d, i = _inputs(4)
    ref = _torch(net, x, d, i, torch.float64)
    ckpt = _ckpt(net)
    ckpt.arrays = {k: v.astype(np.float64) for k, v in ckpt.arrays.items()}
    inf = CrdInference(ckpt, dtype=np.float64)
    force, contact = inf.forward_batch(x)
    np.testing.assert_allclose(force, ref.force_body_n.numpy(), rtol=1e-10, atol=1e-9)
    np.testing.assert_allclose(contact, ref.contact_prob.numpy(), rtol=1e-10, atol=1e-12)


def test_shared_weights_are_mirror_equivariant() -> None:
    """A right leg seeing its left twin's mirrored features predicts the mirrored force."""
    net = _net("shared")
    x, d, i = _inputs(3)
    x[:, 1] = x[:, 0] * MIRROR_SIGNS  # FR = mirror(FL)
    out = _torch(net, x, d, i, torch.float32)
    np.testing.assert_allclose(
        out.force_body_n[:, 1].numpy(),
        out.force_body_n[:, 0].numpy() * FORCE_MIRROR_SIGNS,
        rtol=1e-6,
        atol=1e-5,
    )
    np.testing.assert_allclose(out.contact_prob[:, 1], out.contact_prob[:, 0], rtol=1e-6)


def test_checkpoint_round_trip(tmp_path: Path) -> None:
    net = _net("shared")
    path = tmp_path / "m.npz"
    save_checkpoint(path, _ckpt(net))
    back = network_from_checkpoint(load_checkpoint(path))
    for (k, a), (_, b) in zip(net.state_dict().items(), back.state_dict().items(), strict=True):
        assert torch.equal(a, b), k


def test_missing_checkpoint_says_how_to_make_one(tmp_path: Path) -> None:
    with pytest.raises(CheckpointError, match=r"does not exist.*thrustwalk collect"):
        load_checkpoint(tmp_path / "nope.npz")


def test_incompatible_checkpoints_are_refused(tmp_path: Path) -> None:
    path = tmp_path / "m.npz"
    ckpt = random_checkpoint()
    ckpt.meta = msgspec.structs.replace(ckpt.meta, feature_layout_version=99)
    save_checkpoint(path, ckpt)
    with pytest.raises(CheckpointError, match="feature layout v99"):
        load_checkpoint(path)
    ckpt = random_checkpoint()
    ckpt.arrays["trunk.2.weight"] = ckpt.arrays["trunk.2.weight"][:, :, :100]
    save_checkpoint(path, ckpt)
    with pytest.raises(CheckpointError, match=r"trunk.2.weight has shape"):
        load_checkpoint(path)
    path.write_bytes(b"not a zip")
    with pytest.raises(CheckpointError, match="not readable"):
        load_checkpoint(path)
    np.savez(path, x=np.zeros(3))
    with pytest.raises(CheckpointError, match="no metadata"):
        load_checkpoint(path)


def test_metadata_is_plain_json(tmp_path: Path) -> None:
    path = tmp_path / "m.npz"
    save_checkpoint(path, random_checkpoint())
    with np.load(path, allow_pickle=False) as z:
        meta = json.loads(z["__meta__"].tobytes())
    assert meta["format"] == "thrustwalk-crd" and meta["net"]["sharing"] == "shared"


@pytest.mark.parametrize("sharing", MODES)
def test_thrust_jacobian_matches_finite_differences(sharing: Sharing) -> None:
    net = _net(sharing).double()
    ckpt = _ckpt(net)
    ckpt.arrays = {k: v.astype(np.float64) for k, v in ckpt.arrays.items()}
    inf = CrdInference(ckpt, dtype=np.float64)
    x, d, i = _inputs(1, seed=4)
    jac = inf.thrust_jacobian(x[0], d[0], i[0])
    h = 1e-6
    for leg in range(4):
        up, down = x[0].copy(), x[0].copy()
        up[leg, 20] += h
        down[leg, 20] -= h
        fd = (
            np.asarray(inf.predict(up, d[0], i[0]).residual_rad_s2)
            - np.asarray(inf.predict(down, d[0], i[0]).residual_rad_s2)
        ) / (2 * h)
        np.testing.assert_allclose(jac[:, leg], fd, rtol=1e-5, atol=1e-7)
    # right after predict on the same features, the reused forward pass gives the same J
    inf.predict(x[0], d[0], i[0])
    np.testing.assert_array_equal(inf.thrust_jacobian(x[0], d[0], i[0], forward_done=True), jac)
