"""The per-member, per-call CRD path the stacked pass replaced, kept as the tests' reference.

Operation for operation what the crd core computed before the members and the Jacobian became
one batched pass: per member a forward pass (one subnet: 2-D ``np.dot``; else a batched
``matmul`` over the subnets), the epilogue on Python floats, then a second pass for the thrust
Jacobian (forward-mode tangents through the unaugmented weights, the forward pass's ReLU
masks), the members' means with ``np.mean`` over lists. Not fast, not used outside the tests.

``python -m tests.unit.services.crd.reference`` records the states of a short in-process trot
and cat (crd controller) and writes their reference outputs for the shipped model to
``recorded.npz`` next to this file (rerun it when ``models/crd_default.npz`` changes).
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import msgspec
import numpy as np
import numpy.typing as npt

from shared.config.robot import RobotParams
from shared.crd_checkpoint import Checkpoint
from shared.crd_layout import sharing_layout
from shared.features import FEATURE_SLOTS, contact_lever_arms, leg_features
from shared.layout import N_LEGS
from shared.messages import RobotState
from shared.robot import RobotModel
from thrustwalk.benchmarks.sample import sample_state

FloatArray = npt.NDArray[np.float64]
THRUST_SLOT = FEATURE_SLOTS["thrust"][0].start
RECORDED = Path(__file__).with_name("recorded.npz")
#: The RobotState fields the crd core reads; the rest of a recorded state is sample_state's.
STATE_FIELDS = (
    "base_quat_xyzw",
    "base_rpy_rad",
    "base_lin_vel_m_s",
    "base_ang_vel_rad_s",
    "joint_pos_rad",
    "joint_vel_rad_s",
    "joint_torque_nm",
    "thrust_n",
)
OUTPUTS = ("force_body_n", "contact_prob", "residual_ang_acc_rad_s2", "jacobian", "feature_z")
_ZERO = np.float32(0.0)


def _augmented(w: Any, b: Any, *, hidden: bool) -> Any:
    wb = np.concatenate([w, b], axis=1)
    if not hidden:
        return wb
    one = np.zeros((*wb.shape[:2], 1), dtype=wb.dtype)
    one[:, -1, 0] = 1.0
    return np.concatenate([wb, one], axis=2)


class ReferenceNet:
    """One network, as the single-state path computed it."""

    def __init__(self, ckpt: Checkpoint, dtype: npt.DTypeLike = np.float32) -> None:
        layout = sharing_layout(ckpt.sharing)
        s, ell = layout.n_subnets, layout.legs_per_subnet
        a = ckpt.arrays
        mean = a["feat_mean"].astype(np.float64)
        std = a["feat_std"].astype(np.float64)
        n_layers = len(ckpt.hidden)
        weights = [a[f"trunk.{k}.weight"].astype(np.float64) for k in range(n_layers)]
        biases = [a[f"trunk.{k}.bias"].astype(np.float64) for k in range(n_layers)]
        biases[0] = biases[0] - np.matmul((mean / std)[:, None, :], weights[0])
        weights[0] = weights[0] / std[:, :, None]
        weights.append(np.concatenate([a["force_head.weight"], a["contact_head.weight"]], -1))
        biases.append(np.concatenate([a["force_head.bias"], a["contact_head.bias"]], -1))
        self.layers = [
            (w.astype(dtype), b.astype(dtype)) for w, b in zip(weights, biases, strict=True)
        ]
        self.w = [_augmented(w, b, hidden=k < n_layers) for k, (w, b) in enumerate(self.layers)]
        self.sign = layout.input_signs().reshape(s, ell, -1).astype(dtype)
        self.z_sign = self.sign.reshape(N_LEGS, -1).astype(np.float64)
        self.z_mean = np.repeat(mean, ell, axis=0)
        self.z_inv_std = 1.0 / np.repeat(std, ell, axis=0)
        self.force_mult = layout.force_signs() * float(a["force_scale"])
        self.dtype = dtype
        self.pre: list[Any] = []

    def logits(self, features: FloatArray) -> Any:
        """(4, 4) head outputs; keeps every layer's output (after its ReLU) in ``self.pre``."""
        s, ell = self.sign.shape[:2]
        x = np.ones((s, ell, self.w[0].shape[1]), dtype=self.dtype)
        np.multiply(
            features.reshape(self.sign.shape), self.sign, out=x[..., :-1], casting="same_kind"
        )
        self.pre = []
        last = len(self.w) - 1
        for k, w in enumerate(self.w):
            out = np.empty((s, ell, w.shape[-1]), dtype=self.dtype)
            if s == 1:
                np.dot(x[0], w[0], out=out[0])
            else:
                np.matmul(x, w, out=out)
            if k < last:
                np.maximum(out, _ZERO, out=out)
            self.pre.append(out)
            x = out
        return x.reshape(N_LEGS, 4)

    def predict(
        self, features: FloatArray, lever: FloatArray, inv: FloatArray
    ) -> tuple[list[float], list[float], tuple[float, float, float]]:
        out = self.logits(features).tolist()
        force: list[float] = []
        contact: list[float] = []
        tx = ty = tz = 0.0
        for (ox, oy, oz, logit), (mx, my, mz), (dx, dy, dz) in zip(
            out, self.force_mult.tolist(), lever.tolist(), strict=True
        ):
            fx, fy, fz = ox * mx, oy * my, oz * mz
            c = 1.0 / (1.0 + math.exp(-logit))
            force += (fx, fy, fz)
            contact.append(c)
            tx += c * (dy * fz - dz * fy)
            ty += c * (dz * fx - dx * fz)
            tz += c * (dx * fy - dy * fx)
        (a, b, c0), (d, e, f), (g, h, i) = inv.tolist()
        residual = (a * tx + b * ty + c0 * tz, d * tx + e * ty + f * tz, g * tx + h * ty + i * tz)
        return force, contact, residual

    def thrust_jacobian(self, features: FloatArray, lever: FloatArray, inv: FloatArray) -> Any:
        out = self.logits(features).astype(np.float64)
        w0 = self.layers[0][0]
        t = self.sign[..., THRUST_SLOT, None] * w0[:, None, THRUST_SLOT, :]
        for k in range(1, len(self.layers)):
            relu_on = self.pre[k - 1][..., : t.shape[-1]] > 0.0
            t = np.matmul(t * relu_on, self.layers[k][0])
        dout = np.asarray(t, dtype=np.float64).reshape(N_LEGS, 4)
        force, dforce = out[:, :3] * self.force_mult, dout[:, :3] * self.force_mult
        c = 1.0 / (1.0 + np.exp(-out[:, 3]))
        dc = c * (1.0 - c) * dout[:, 3]
        deff = dc[:, None] * force + c[:, None] * dforce
        torque = np.cross(np.asarray(lever, dtype=np.float64), deff)
        return np.asarray(np.asarray(inv, dtype=np.float64) @ torque.T)

    def feature_z(self, features: FloatArray) -> float:
        z = (np.asarray(features) * self.z_sign - self.z_mean) * self.z_inv_std
        return float(np.abs(np.asarray(z, dtype=np.float64)).max())


@dataclass(frozen=True)
class Reference:
    """One network or the mean of several, with the outputs the crd core publishes."""

    nets: tuple[ReferenceNet, ...]
    mean: bool

    @classmethod
    def of(cls, ckpt: Checkpoint, dtype: npt.DTypeLike = np.float32) -> Reference:
        if not ckpt.members:
            return cls((ReferenceNet(ckpt, dtype),), mean=False)
        return cls(tuple(ReferenceNet(m, dtype) for m in ckpt.members), mean=True)

    def outputs(self, features: FloatArray, lever: FloatArray, inv: FloatArray) -> dict[str, Any]:
        """force (12,), contact (4,), residual (3,), Jacobian (12,) row-major, feature_z."""
        preds = [n.predict(features, lever, inv) for n in self.nets]
        jacs = [n.thrust_jacobian(features, lever, inv) for n in self.nets]
        z = max(n.feature_z(features) for n in self.nets)
        if not self.mean:
            f, c, r = preds[0]
            jac = jacs[0]
        else:
            forces = [np.asarray(p[0]).reshape(-1, 3) for p in preds]
            contacts = [np.asarray(p[1]) for p in preds]
            cm = np.mean(contacts, axis=0)
            cf = np.mean([f * k[..., None] for f, k in zip(forces, contacts, strict=True)], axis=0)
            plain = np.mean(forces, axis=0)
            safe = np.maximum(cm, 1e-9)[..., None]
            f = np.where(cm[..., None] > 1e-9, cf / safe, plain).ravel().tolist()
            c = cm.tolist()
            r = tuple(np.mean([p[2] for p in preds], axis=0).tolist())
            jac = np.asarray(np.mean(jacs, axis=0), dtype=np.float64)
        return {
            "force_body_n": np.asarray(f),
            "contact_prob": np.asarray(c),
            "residual_ang_acc_rad_s2": np.asarray(r),
            "jacobian": np.asarray(jac.ravel()),
            "feature_z": np.asarray(z),
        }

    def of_state(self, state: RobotState, model: RobotModel, params: RobotParams) -> dict[str, Any]:
        """:meth:`outputs` of ``state``'s features, as the crd core builds them."""
        kin = model.kinematics(np.asarray(state.joint_pos_rad))
        features = leg_features(state, kin)
        lever = contact_lever_arms(state, kin, params.contact.foot_radius_m)
        inv = np.asarray(np.linalg.inv(kin.inertia_kg_m2), dtype=np.float64)
        return self.outputs(features, lever, inv)


def recorded_states() -> list[RobotState]:
    """The states of :data:`RECORDED` (every field the crd core reads; the rest sample_state's)."""
    with np.load(RECORDED) as data:
        fields = {name: data[name] for name in STATE_FIELDS}
        ticks = data["tick"]
    return [
        msgspec.structs.replace(
            sample_state(int(tick)),
            **{name: tuple(fields[name][k].tolist()) for name in STATE_FIELDS},
        )
        for k, tick in enumerate(ticks)
    ]


def run_chain(scenario: str, duration_s: float) -> list[RobotState]:
    """The states the crd core answers in an in-process lockstep run of ``scenario`` (crd)."""
    from thrustwalk.episode import EpisodeSpec  # noqa: PLC0415
    from thrustwalk.experiments.inproc import Chain  # noqa: PLC0415

    cfg = EpisodeSpec(scenario=scenario, controller="crd", duration_s=duration_s).load()
    chain = Chain(cfg, "crd")
    seen: list[RobotState] = []
    inner = chain.crd

    class Recording:
        def predict(self, state: RobotState) -> Any:
            seen.append(state)
            return inner.predict(state)

    chain.crd = Recording()
    try:
        state = chain.state
        end = round(cfg.scenario.duration_s * cfg.rates.control_hz)
        while state.tick < end:
            state = chain.step(state)
    finally:
        chain.close()
    return seen


def main() -> None:
    """Record trot and cat (3 s each, every 5th crd state) and their reference outputs."""
    from shared.crd_checkpoint import load_checkpoint, resolve_checkpoint_path  # noqa: PLC0415
    from shared.robot import load_robot  # noqa: PLC0415
    from tests.unit.crd_helpers import stack  # noqa: PLC0415

    cfg = stack()
    ckpt = load_checkpoint(resolve_checkpoint_path(cfg.crd.checkpoint, Path(cfg.configs_dir)))
    model, params = load_robot(cfg)
    states = [s for scen in ("trot", "cat") for s in run_chain(scen, 3.0)[::5]]
    ref = Reference.of(ckpt)
    outs = [ref.of_state(s, model, params) for s in states]
    arrays: dict[str, Any] = {
        "model_id": np.asarray(ckpt.model_id),
        "tick": np.asarray([s.tick for s in states]),
    }
    arrays |= {name: np.asarray([getattr(s, name) for s in states]) for name in STATE_FIELDS}
    arrays |= {name: np.stack([o[name] for o in outs]) for name in OUTPUTS}
    np.savez_compressed(RECORDED, **arrays)
    print(f"{len(states)} states -> {RECORDED}", file=sys.stderr)


if __name__ == "__main__":
    main()
