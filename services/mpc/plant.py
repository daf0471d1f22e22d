"""A simple attitude plant for tests and the benchmark: a free rigid body driven by thrust.

Not the simulator: no legs, no ground. It integrates, in 1 ms substeps (semi-implicit Euler),

    θ̇ = T(θ) ω,   ω̇ = M f + a_dist,   v̇ = (v_cmd - v) / τ,   f = c_f v²

with θ = (roll, pitch, yaw) Z-Y-X [rad], ω body rates [rad/s], M = I⁻¹ B_τ [rad/s² per N], a
disturbance angular acceleration a_dist [rad/s², body] and a first-order lag on the ROTOR SPEED
(as the simulator has), so the MPC's thrust-lag model is an approximation of it, not a copy.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from services.mpc.model import euler_rate_matrix
from shared.layout import N_PROPS

FloatArray = npt.NDArray[np.float64]


class AttitudePlant:
    """Free-body attitude dynamics with lagged, non-negative thrust (see the module docstring)."""

    def __init__(
        self,
        acc_per_thrust: FloatArray,
        c_f: float,
        time_constant_s: float | None,
        substep_s: float = 1e-3,
    ) -> None:
        """Start at rest, level, with the rotors stopped."""
        self.m = np.asarray(acc_per_thrust, dtype=np.float64)
        self.c_f = c_f
        self.tau = time_constant_s
        self.substep_s = substep_s
        self.theta = np.zeros(3)
        self.omega = np.zeros(3)
        self.speed = np.zeros(N_PROPS)

    @property
    def thrust_n(self) -> FloatArray:
        """(4,) thrust applied now [N]."""
        return np.asarray(self.c_f * self.speed**2)

    def step(self, thrust_cmd_n: FloatArray, duration_s: float, dist_rad_s2: FloatArray) -> None:
        """Hold ``thrust_cmd_n`` (clipped at 0) and the disturbance for ``duration_s``."""
        v_cmd = np.sqrt(np.clip(np.asarray(thrust_cmd_n, dtype=np.float64), 0.0, None) / self.c_f)
        n = max(1, math.ceil(duration_s / self.substep_s - 1e-9))
        h = duration_s / n
        for _ in range(n):
            if self.tau is None:
                self.speed = v_cmd.copy()
            else:
                self.speed = v_cmd + (self.speed - v_cmd) * math.exp(-h / self.tau)
            self.omega = self.omega + h * (self.m @ self.thrust_n + dist_rad_s2)
            self.theta = self.theta + h * (euler_rate_matrix(self.theta) @ self.omega)
