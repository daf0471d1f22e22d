"""Base state on hardware: attitude from the FC, joints from the servos, velocity from both.

Base linear velocity (world frame) is a complementary filter of two sources:

* Leg kinematics: a foot on the ground does not move, so each foot i gives
  ``v_i = -R_WB (ω_B × p_i + J_i q̇_i)`` (p_i, J_i in the base frame, shared.robot). No contact
  sensor exists, so each foot is weighted by how close it is to the lowest foot in the world
  frame, ``w_i = exp(-(z_i - z_min) / σ)`` with σ = ``stance_height_sigma_m``; swing feet
  (higher) hardly count. ``v_kin = Σ w_i v_i / Σ w_i``.
* IMU: the accelerometer's specific force f_B integrates to ``v̇ = R_WB f_B + g_W``.

Per tick of length Δt: predict ``v⁻ = v + (R_WB f_B + g_W) Δt`` (skipped without a fresh IMU
sample), correct ``v = v⁻ + k (v_kin - v⁻)`` with ``k = Δt / (τ + Δt)``. Kinematics rule below
the crossover ``1 / (2π τ)`` (no drift), the IMU above it (no kinematic noise from
foot slip and touchdown impacts). A constant accelerometer bias b gives a steady error b·τ.

Base position: height from the same weighted feet (ground at z = 0, foot radius added), x and y
integrated from the velocity (dead reckoning: it drifts, and says so in docs/hardware.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from shared.config.hardware import EstimatorConfig
from shared.robot import RobotModel
from shared.rotations import rpy_to_matrix

FloatArray = npt.NDArray[np.float64]
G_WORLD = np.array([0.0, 0.0, -9.80665])


@dataclass(frozen=True)
class BaseEstimate:
    """One tick's estimate (world frame W unless said otherwise)."""

    pos_m: FloatArray  # (3,) x, y dead reckoned; z from the feet
    lin_vel_m_s: FloatArray  # (3,) filtered
    lin_vel_kin_m_s: FloatArray  # (3,) leg kinematics alone (diagnostics)
    feet_body_m: FloatArray  # (4, 3) foot sphere centres in B
    stance_weight: FloatArray  # (4,) normalised kinematic weights


def kinematic_velocity(
    *,
    r_wb: FloatArray,
    omega_b: FloatArray,
    feet_b: FloatArray,
    jacobians: FloatArray,
    qd: FloatArray,
    sigma_m: float,
) -> tuple[FloatArray, FloatArray]:
    """(v_kin in W, normalised weights) from the feet (module docstring)."""
    z = (feet_b @ r_wb.T)[:, 2]
    w = np.exp(-(z - z.min()) / sigma_m)
    w /= w.sum()
    foot_vel_b = np.einsum("lij,lj->li", jacobians, qd.reshape(4, 3))
    v_i = -(np.cross(omega_b, feet_b) + foot_vel_b) @ r_wb.T
    return np.asarray(w @ v_i, dtype=np.float64), np.asarray(w, dtype=np.float64)


class VelocityFilter:
    """The complementary filter of the module docstring; pure, one call per tick."""

    def __init__(self, tau_s: float) -> None:
        """``tau_s``: crossover time constant."""
        self.tau_s = tau_s
        self.v = np.zeros(3)
        self._started = False

    def update(self, v_kin: FloatArray, acc_world: FloatArray | None, dt_s: float) -> FloatArray:
        """Advance by ``dt_s`` with the IMU's world acceleration (or None) and correct."""
        if not self._started:
            self.v, self._started = np.array(v_kin, dtype=np.float64), True
            return self.v.copy()
        predicted = self.v + (acc_world * dt_s if acc_world is not None else 0.0)
        k = dt_s / (self.tau_s + dt_s)
        self.v = predicted + k * (np.asarray(v_kin) - predicted)
        return self.v.copy()


class BaseEstimator:
    """Kinematics + filter + position for the hardware plant."""

    def __init__(self, model: RobotModel, cfg: EstimatorConfig, foot_radius_m: float) -> None:
        """The robot model (FK, Jacobians) and the filter settings."""
        self.model = model
        self.cfg = cfg
        self.foot_radius_m = foot_radius_m
        self.filter = VelocityFilter(cfg.velocity_tau_s)
        self.xy_m = np.zeros(2)

    def update(
        self,
        *,
        rpy_rad: FloatArray,
        omega_b: FloatArray,
        specific_force_b: FloatArray | None,
        q: FloatArray,
        qd: FloatArray,
        dt_s: float,
    ) -> BaseEstimate:
        """One tick: attitude and joints in, base position and velocity out."""
        r_wb = rpy_to_matrix(rpy_rad)
        feet = self.model.foot_positions_body(q)
        jac = self.model.foot_jacobians_body(q)
        v_kin, w = kinematic_velocity(
            r_wb=r_wb,
            omega_b=omega_b,
            feet_b=feet,
            jacobians=jac,
            qd=qd,
            sigma_m=self.cfg.stance_height_sigma_m,
        )
        acc = None if specific_force_b is None else r_wb @ specific_force_b + G_WORLD
        v = self.filter.update(v_kin, acc, dt_s)
        self.xy_m += v[:2] * dt_s
        z = -float(w @ (feet @ r_wb.T)[:, 2]) + self.foot_radius_m
        pos = np.array([self.xy_m[0], self.xy_m[1], max(z, 0.0)])
        return BaseEstimate(pos, v, v_kin, feet, w)


def crossover_hz(tau_s: float) -> float:
    """The filter's crossover frequency."""
    return 1.0 / (2.0 * math.pi * tau_s)
