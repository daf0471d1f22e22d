"""Online check of the learned residual: fade it while it predicts worse than the nominal model.

At each crd-mode solve the MPC has the body rate ω_k, the applied thrust f_k, the nominal thrust
model M_k and the network's residual r_k for the step [t_k, t_k+Δt]. One solve later the step
has happened and is measured the way the training target is (thrustwalk/learn/dataset.py):

    ω̇_meas = (ω_k+1 − ω_k) / Δt,  ω̇_nom = M_k (f_k + f_k+1) / 2,
    e_nom = ω̇_meas − ω̇_nom,      e_crd = e_nom − r_k.

Exponential averages of |e_nom|² and |e_crd|² (time constant τ) give the weight: 1 while the
network's recent error is at most the nominal model's, falling linearly to 0 at twice it. Why:
the trust region (``mpc.crd.trust_z``) only sees the inputs; a push far beyond the training
range leaves the inputs in range for a while and the dynamics not, and the CRD MPC then acts
on predictions that no longer hold (a 40 N push, docs/decisions.md). This checks the output
against what the robot does, in the units the network was trained in, with no scenario rule.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class _Step:
    tick: int
    omega_rad_s: FloatArray
    thrust_n: FloatArray
    m_nominal: FloatArray
    residual_rad_s2: FloatArray


class ConsistencyGate:
    """Running comparison of the nominal and the nominal + CRD one-step predictions."""

    def __init__(self, time_constant_s: float, dt_s: float, every_ticks: int) -> None:
        """``dt_s``: the MPC step; ``every_ticks``: control ticks per MPC step."""
        self.decay = math.exp(-dt_s / time_constant_s)
        self.dt_s = dt_s
        self.every_ticks = every_ticks
        self.err_nominal = 0.0  # running mean of |e_nom|² [(rad/s²)²]
        self.err_crd = 0.0
        self._last: _Step | None = None

    def reset(self) -> None:
        """Forget everything (a plant reset, a mode change)."""
        self.err_nominal = self.err_crd = 0.0
        self._last = None

    def observe(
        self,
        tick: int,
        omega_rad_s: FloatArray,
        thrust_n: FloatArray,
        m_nominal: FloatArray,
        residual_rad_s2: FloatArray,
    ) -> None:
        """Score the previous step's prediction against this state; remember this one.

        A gap (a missed solve, a nominal fallback) starts over from this step: the previous
        prediction was for another interval.
        """
        last = self._last
        if last is not None and tick - last.tick == self.every_ticks:
            measured = (omega_rad_s - last.omega_rad_s) / self.dt_s
            e_nom = measured - last.m_nominal @ (0.5 * (last.thrust_n + thrust_n))
            e_crd = e_nom - last.residual_rad_s2
            a = self.decay
            self.err_nominal = a * self.err_nominal + (1.0 - a) * float(e_nom @ e_nom)
            self.err_crd = a * self.err_crd + (1.0 - a) * float(e_crd @ e_crd)
        self._last = _Step(tick, omega_rad_s, thrust_n, m_nominal, residual_rad_s2)

    def weight(self) -> float:
        """1 while the CRD error is at most the nominal's, 0 from twice it (linear between)."""
        if self.err_crd <= self.err_nominal:
            return 1.0
        if self.err_nominal <= 0.0:
            return 0.0
        return max(0.0, 2.0 - self.err_crd / self.err_nominal)
