"""Propulsion unit model: rotor speed with a first-order lag, thrust c_f v², rotor drag torque.

Per unit i (DESIGN.md, robot model; ``shared.config.robot.ThrusterParams``):

* the speed command is clamped to ``[0, v_max]``;
* the rotor speed follows it with a first-order lag of time constant tau, integrated EXACTLY
  over each physics step (``v += (v_cmd - v)(1 - exp(-dt / tau))``), so the result does not
  depend on the step size;
* thrust ``f = thrust_scale * c_f * v²`` along the current prop axis e_i (``thrust_scale`` is
  the domain's: a plant whose c_f differs from the controller's model);
* the rotor's reaction (drag) torque on the body ``d = -spin_i * c_tau * f * e_i``.

No PyBullet here; the plant turns f and d into PyBullet world-frame forces at the prop hub.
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
    """The four propulsion units' state (rotor speeds) and their outputs.

    State and outputs are Python floats (the plant reads them every physics step);
    ``speed_rad_s``, ``speed_cmd_rad_s`` and ``thrust_n()`` are array copies of them.
    """

    def __init__(self, params: ThrusterParams, dt_s: float, thrust_scale: float = 1.0) -> None:
        """Units with ``params``, stepped every ``dt_s`` (the physics step)."""
        self.params = params
        self.c_f = params.c_f_n_s2_per_rad2 * thrust_scale
        self.v_max_rad_s = params.v_max_rad_s
        self._alpha = 1.0 - math.exp(-dt_s / params.time_constant_s)
        self._spin = np.asarray(params.spin_direction, dtype=np.float64)
        #: drag torque per newton of thrust along the unit's axis, -spin_i * c_tau
        self.drag_nm_per_n: list[float] = (-self._spin * params.c_tau_m).tolist()
        self.speed: list[float] = [0.0] * N_PROPS  # rotor speeds [rad/s]
        self.speed_cmd: list[float] = [0.0] * N_PROPS  # their targets [rad/s]
        self.thrust: list[float] = [0.0] * N_PROPS  # c_f v² of each unit now [N]
        self.active = False  # whether any rotor turns (then the plant applies forces)

    @property
    def speed_rad_s(self) -> FloatArray:
        """(4,) rotor speeds [rad/s] (a copy)."""
        return np.array(self.speed, dtype=np.float64)

    @property
    def speed_cmd_rad_s(self) -> FloatArray:
        """(4,) speed targets [rad/s] (a copy)."""
        return np.array(self.speed_cmd, dtype=np.float64)

    def command(self, speed_rad_s: npt.ArrayLike) -> None:
        """Set the speed targets (clamped to [0, v_max])."""
        v_max = self.v_max_rad_s
        self.speed_cmd = [
            0.0 if v < 0.0 else (v_max if v > v_max else v)
            for v in np.asarray(speed_rad_s, dtype=np.float64).tolist()
        ]

    def step(self) -> None:
        """Advance the rotor speeds by one physics step of the lag."""
        cmd, speed = self.speed_cmd, self.speed
        if not (any(cmd) or any(speed)):
            return  # idle: nothing to integrate (the common case while standing)
        a = self._alpha
        new = []
        for v, c in zip(speed, cmd, strict=True):
            nxt = v + (c - v) * a
            new.append(0.0 if c == 0.0 and nxt < _STOPPED_RAD_S else nxt)  # spun down: stops
        self._set(new)

    def set_speed(self, speed_rad_s: npt.ArrayLike) -> None:
        """Force the rotor speeds (and their targets) to ``speed_rad_s``: resets and tests."""
        self.command(speed_rad_s)
        self._set(list(self.speed_cmd))

    def _set(self, speed: list[float]) -> None:
        c_f = self.c_f
        self.speed = speed
        self.thrust = [c_f * (v * v) for v in speed]
        self.active = max(speed) > 0.0  # speeds are >= 0

    def thrust_n(self) -> FloatArray:
        """(4,) thrust of each unit now, along its axis [N] (a copy)."""
        return np.array(self.thrust, dtype=np.float64)

    def drag_torque_nm(self, axes: FloatArray, thrust_n: FloatArray) -> FloatArray:
        """(4, 3) rotor reaction torques on the body for unit axes ``axes`` (4, 3), same frame."""
        scale = np.asarray(self.drag_nm_per_n) * thrust_n
        return np.asarray(scale[:, None] * axes, dtype=np.float64)

    def any_active(self) -> bool:
        """Whether any rotor turns (the plant skips force application when none does)."""
        return self.active
