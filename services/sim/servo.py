"""Joint servo model: a Dynamixel in position mode, as a PD law with the motor's limits.

Computed by the plant at PHYSICS rate and applied as joint torques (PyBullet TORQUE_CONTROL):

    tau = kp (q_target - q) - kd qdot

then limited by the servo's torque limit (9.9 N·m hips, 10.6 N·m knees) and its speed limit
(3 rad/s): the torque available IN the direction of motion is the full limit up to
``1 - SPEED_RAMP`` of the speed limit and falls linearly to zero at it; opposing (braking) torque
keeps the full limit. So the servo cannot drive a joint faster than its limit, without the
chatter of a hard cut, and the PD law holds exactly below 90 % of the limit (which the gait's
feed-forward relies on). A DC-motor line from stall to no-load speed would be the alternative;
it needs a no-load speed the robot params do not give, and at 3 rad/s it would leave no torque.
Coulomb joint friction is NOT here: PyBullet's implicit velocity motor models it (see
``services.sim.world``), which stays stable at stick.

Pure numpy; no PyBullet.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from shared.config.robot import ServoParams

FloatArray = npt.NDArray[np.float64]
#: Fraction of the speed limit over which the torque along the motion ramps down to zero.
SPEED_RAMP = 0.1


class ServoBank:
    """The 12 servos: gains, torque limits and the speed envelope, in layout joint order."""

    def __init__(self, params: ServoParams, kp_scale: float = 1.0) -> None:
        """Gains and limits from ``params``; ``kp_scale`` is the domain's servo_kp_scale."""
        self.kp_nm_per_rad = np.asarray(params.kp_nm_per_rad(), dtype=np.float64) * kp_scale
        self.kd_nm_s_per_rad = np.asarray(params.kd_nm_s_per_rad(), dtype=np.float64)
        self.torque_limit_nm = np.asarray(params.torque_limits_nm(), dtype=np.float64)
        self.speed_limit_rad_s = float(params.speed_limit_rad_s)
        self._full_torque_speed = (1.0 - SPEED_RAMP) * self.speed_limit_rad_s

    def torque_nm(
        self, target_rad: FloatArray, pos_rad: FloatArray, vel_rad_s: FloatArray
    ) -> FloatArray:
        """The torque each servo applies now, after the torque-speed envelope."""
        tau = self.kp_nm_per_rad * (target_rad - pos_rad) - self.kd_nm_s_per_rad * vel_rad_s
        return self.limit(tau, vel_rad_s)

    def limit(self, tau_nm: FloatArray, vel_rad_s: FloatArray) -> FloatArray:
        """Clip ``tau_nm`` to the envelope at joint speeds ``vel_rad_s``.

        Written with ufuncs (not ``np.clip``, whose wrapper costs more than the math here):
        this runs every physics step.
        """
        lim = self.torque_limit_nm
        speed = np.abs(vel_rad_s)
        if speed.max() <= self._full_torque_speed:  # the common case: only the torque limit
            return np.minimum(np.maximum(tau_nm, -lim), lim)
        margin = (1.0 - speed / self.speed_limit_rad_s) / SPEED_RAMP
        available = lim * np.minimum(np.maximum(margin, 0.0), 1.0)
        moving_up = vel_rad_s >= 0.0
        upper = np.where(moving_up, available, lim)
        lower = np.where(moving_up, -lim, -available)
        return np.minimum(np.maximum(tau_nm, lower), upper)


class DelayLine:
    """A fixed delay of ``delay_ticks`` control ticks on a vector command (0 = no delay).

    ``push(value)`` once per tick returns the value pushed ``delay_ticks`` ticks ago (the
    initial value until then), so the delay is exact in ticks and deterministic.
    """

    def __init__(self, delay_ticks: int, initial: FloatArray) -> None:
        """A line whose every slot starts at ``initial``."""
        if delay_ticks < 0:
            raise ValueError(f"delay_ticks must be >= 0, got {delay_ticks}")
        self.delay_ticks = delay_ticks
        self._slots = [np.array(initial, dtype=np.float64) for _ in range(delay_ticks + 1)]
        self._head = 0

    def push(self, value: FloatArray) -> FloatArray:
        """Insert this tick's value; return the one that takes effect this tick."""
        self._slots[self._head] = np.array(value, dtype=np.float64)
        self._head = (self._head + 1) % len(self._slots)
        return self._slots[self._head]
