"""Propulsion unit model: rotor speed with a first-order lag, thrust c_f v², rotor drag torque.

Per unit i (DESIGN.md, robot model; ``shared.config.robot.ThrusterParams``):

* the speed command is clamped to ``[0, v_max]``;
* the rotor speed follows it with a first-order lag of time constant tau, integrated EXACTLY
  over each physics step (``v += (v_cmd - v)(1 - exp(-dt / tau))``), so the result does not
  depend on the step size;
* thrust ``f = thrust_scale * c_f * v²`` along the current prop axis e_i (``thrust_scale`` is
  the domain's: a plant whose c_f differs from the controller's model);
* the rotor's reaction (drag) torque on the body ``d = -spin_i * c_tau * f * e_i``.

Pure numpy; the plant turns f and d into PyBullet world-frame forces at the prop hub.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from shared.config.robot import ThrusterParams
from shared.layout import N_PROPS

FloatArray = npt.NDArray[np.float64]
_STOPPED_RAD_S = 1e-3  # below this (thrust < 1e-10 N) a rotor commanded to 0 counts as stopped


class ThrusterBank:
    """The four propulsion units' state (rotor speeds) and their outputs."""

    def __init__(self, params: ThrusterParams, dt_s: float, thrust_scale: float = 1.0) -> None:
        """Units with ``params``, stepped every ``dt_s`` (the physics step)."""
        self.params = params
        self.c_f = params.c_f_n_s2_per_rad2 * thrust_scale
        self.v_max_rad_s = params.v_max_rad_s
        self._alpha = 1.0 - math.exp(-dt_s / params.time_constant_s)
        self._spin = np.asarray(params.spin_direction, dtype=np.float64)
        self.speed_rad_s: FloatArray = np.zeros(N_PROPS)
        self.speed_cmd_rad_s: FloatArray = np.zeros(N_PROPS)

    def command(self, speed_rad_s: FloatArray) -> None:
        """Set the speed targets (clamped to [0, v_max])."""
        self.speed_cmd_rad_s = np.clip(
            np.asarray(speed_rad_s, dtype=np.float64), 0.0, self.v_max_rad_s
        )

    def step(self) -> None:
        """Advance the rotor speeds by one physics step of the lag."""
        if not (self.speed_cmd_rad_s.any() or self.speed_rad_s.any()):
            return  # idle: nothing to integrate (the common case while standing)
        v = self.speed_rad_s + (self.speed_cmd_rad_s - self.speed_rad_s) * self._alpha
        v[(self.speed_cmd_rad_s == 0.0) & (v < _STOPPED_RAD_S)] = 0.0  # a spun-down rotor stops
        self.speed_rad_s = v

    def set_speed(self, speed_rad_s: FloatArray) -> None:
        """Force the rotor speeds (and their targets) to ``speed_rad_s``: resets and tests."""
        self.command(speed_rad_s)
        self.speed_rad_s = self.speed_cmd_rad_s.copy()

    def thrust_n(self) -> FloatArray:
        """(4,) thrust of each unit now, along its axis [N]."""
        return self.c_f * self.speed_rad_s**2

    def drag_torque_nm(self, axes: FloatArray, thrust_n: FloatArray) -> FloatArray:
        """(4, 3) rotor reaction torques on the body for unit axes ``axes`` (4, 3), same frame."""
        scale = -self._spin * self.params.c_tau_m * thrust_n
        return np.asarray(scale[:, None] * axes, dtype=np.float64)

    def any_active(self) -> bool:
        """Whether any rotor turns (the plant skips force application when none does)."""
        return bool(np.any(self.speed_rad_s > 0.0))
