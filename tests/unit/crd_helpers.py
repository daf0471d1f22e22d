"""Shared fixtures-as-functions for the CRD unit tests (synthetic states, robot, samples)."""

from __future__ import annotations

import functools
import math

import msgspec
import numpy as np
import numpy.typing as npt

from shared.config import StackConfig, load_stack
from shared.config.robot import RobotParams
from shared.crd_layout import sharing_layout
from shared.features import N_FEATURES
from shared.messages import CrdPrediction, RobotState
from shared.robot import RobotModel, load_robot
from thrustwalk.benchmarks.sample import sample_state
from thrustwalk.learn.dataset import Samples

FloatArray = npt.NDArray[np.float64]


@functools.cache
def stack() -> StackConfig:
    """The default stack config."""
    return load_stack([])


@functools.cache
def robot() -> tuple[RobotModel, RobotParams]:
    """The default robot model and parameters."""
    return load_robot(stack())


def quat_from_rpy(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of Z-Y-X Euler angles."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    )


def random_state(rng: np.random.Generator, tick: int = 0) -> RobotState:
    """A state with every field random but plausible (tilted base, moving legs, thrust)."""
    rpy = (float(rng.uniform(-0.2, 0.2)), float(rng.uniform(-0.2, 0.2)), float(rng.uniform(-3, 3)))
    q = np.asarray(sample_state().joint_pos_rad) + rng.uniform(-0.3, 0.3, 12)
    return msgspec.structs.replace(
        sample_state(tick),
        base_rpy_rad=rpy,
        base_quat_xyzw=quat_from_rpy(*rpy),
        base_lin_vel_m_s=tuple(rng.uniform(-0.5, 0.5, 3).tolist()),
        base_ang_vel_rad_s=tuple(rng.uniform(-1, 1, 3).tolist()),
        joint_pos_rad=tuple(q.tolist()),
        joint_vel_rad_s=tuple(rng.uniform(-3, 3, 12).tolist()),
        joint_torque_nm=tuple(rng.uniform(-2, 2, 12).tolist()),
        thrust_n=tuple(rng.uniform(0, 20, 4).tolist()),
        foot_force_world_n=tuple(rng.uniform(-5, 30, 12).tolist()),
        base_ang_acc_rad_s2=tuple(rng.uniform(-5, 5, 3).tolist()),
    )


def synthetic_samples(n: int, seed: int, labels: bool = True) -> Samples:
    """Samples whose target is exactly the physics layer of a known force law."""
    rng = np.random.default_rng(seed)
    features = rng.normal(size=(n, 4, N_FEATURES))
    lever = np.tile(
        np.array([[0.2, 0.1, -0.45], [0.2, -0.1, -0.45], [-0.2, 0.1, -0.45], [-0.2, -0.1, -0.45]]),
        (n, 1, 1),
    ) + rng.normal(0, 0.01, (n, 4, 3))
    inertia_inv = np.tile(np.linalg.inv(np.diag([0.06, 0.2, 0.22])), (n, 1, 1))
    # A mirror-symmetric law (as the robot is): defined on the mirrored features of each leg,
    # the force mapped back to the leg's own frame.
    layout = sharing_layout("shared")
    x = features * layout.input_signs()
    contact = (x[..., 0] > 0).astype(np.float64)
    force = np.stack([2 * x[..., 3], -3 * x[..., 4], 16 + 5 * x[..., 5]], -1)
    force = force * layout.force_signs()
    torque = np.cross(lever, force * contact[..., None]).sum(axis=1)
    residual = np.einsum("nij,nj->ni", inertia_inv, torque)
    return Samples(
        tick=np.arange(n, dtype=np.int64),
        t_s=np.arange(n, dtype=np.float64) * 0.002,
        features=features,
        lever_m=lever,
        inertia_inv=inertia_inv,
        ang_acc_true=residual + 1.0,
        ang_acc_nominal=np.ones((n, 3)),
        contact=contact if labels else None,
        force_body_n=force * contact[..., None] if labels else None,
    )


def crd_prediction(
    tick: int,
    *,
    jac: npt.NDArray[np.float64] | None = None,
    residual: tuple[float, float, float] = (0.0, 0.0, 0.0),
    feature_z_max: float = 0.0,
) -> CrdPrediction:
    """A hand-made prediction for the MPC's tests: every leg in contact at m g / 4, the given
    residual, J (3, 4) or the message's "not computed" zeros, and z-score."""
    extra = {} if jac is None else {"residual_thrust_jacobian": tuple(jac.ravel().tolist())}
    return CrdPrediction(
        tick=tick,
        force_body_n=(0.0, 0.0, 16.0) * 4,
        contact_prob=(1.0,) * 4,
        residual_ang_acc_rad_s2=residual,
        model_id="test",
        infer_us=1.0,
        feature_z_max=feature_z_max,
        **extra,
    )
