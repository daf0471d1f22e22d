"""Random thrust on top of the MPC's command, for CRD data collection (``mpc.excitation``).

The CRD network learns ω̇_res as a function of, among others, the applied thrust. With the
nominal MPC alone the thrust is a function of the state (the policy), so the data cannot tell
the thrust's own effect on the residual apart from the state's, and a controller that
linearises the learned model in thrust (``mpc.crd.linearize_thrust``) gets a Jacobian of the
policy rather than of the plant. Independent excitation breaks that dependence.

The excitation is Gaussian per propeller, zero-mean, standard deviation ``std_n``, held for
``hold_s`` of SIM time (so a lockstep run with the same seed gets the same sequence), and the
sum is clipped to [0, f_max]. It is a function of (seed, tick) only.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from shared.config.mpc import MpcExcitationConfig
from shared.layout import N_PROPS

FloatArray = npt.NDArray[np.float64]


class ThrustExcitation:
    """``apply(tick, command)`` adds the excitation of the hold interval holding ``tick``."""

    def __init__(self, cfg: MpcExcitationConfig, control_dt_s: float, f_max_n: float) -> None:
        self.std_n = cfg.std_n
        self.seed = cfg.seed
        self.hold_ticks = max(1, round(cfg.hold_s / control_dt_s))
        self.f_max_n = f_max_n
        self._index = -1
        self._noise = np.zeros(N_PROPS)

    @property
    def enabled(self) -> bool:
        """Whether any excitation is added."""
        return self.std_n > 0.0

    def noise(self, tick: int) -> FloatArray:
        """(4,) the excitation [N] for ``tick`` (zeros when disabled)."""
        if not self.enabled:
            return np.zeros(N_PROPS)
        index = tick // self.hold_ticks
        if index != self._index:
            rng = np.random.default_rng([self.seed, index])
            self._noise = rng.normal(0.0, self.std_n, N_PROPS)
            self._index = index
        return self._noise.copy()

    def apply(self, tick: int, command_n: FloatArray) -> FloatArray:
        """``command_n`` + the excitation for ``tick``, clipped to [0, f_max] [N]."""
        if not self.enabled:
            return command_n
        return np.clip(command_n + self.noise(tick), 0.0, self.f_max_n)
