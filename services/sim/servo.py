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

No PyBullet here.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from shared.config.robot import ServoParams

FloatArray = npt.NDArray[np.float64]
#: Fraction of the speed limit over which the torque along the motion ramps down to zero.
SPEED_RAMP = 0.1


class ServoBank:
    """The 12 servos: gains, torque limits and the speed envelope, in layout joint order.

    The law runs on Python floats (``torques``): the plant evaluates it every physics step on
    PyBullet's tuples, where twelve scalar updates cost less than the numpy calls (and their
    array conversions) would. ``torque_nm`` and ``limit`` are the same law on arrays.
    """

    def __init__(self, params: ServoParams, kp_scale: float = 1.0) -> None:
        """Gains and limits from ``params``; ``kp_scale`` is the domain's servo_kp_scale."""
        self.kp_nm_per_rad = np.asarray(params.kp_nm_per_rad(), dtype=np.float64) * kp_scale
        self.kd_nm_s_per_rad = np.asarray(params.kd_nm_s_per_rad(), dtype=np.float64)
        self.torque_limit_nm = np.asarray(params.torque_limits_nm(), dtype=np.float64)
        self.speed_limit_rad_s = float(params.speed_limit_rad_s)
        self._full_torque_speed = (1.0 - SPEED_RAMP) * self.speed_limit_rad_s
        self._kp: list[float] = self.kp_nm_per_rad.tolist()
        self._kd: list[float] = self.kd_nm_s_per_rad.tolist()
        self._lim: list[float] = self.torque_limit_nm.tolist()
        self._neg_lim = [-x for x in self._lim]

    def torques(
        self, target_rad: Sequence[float], pos_rad: Sequence[float], vel_rad_s: Sequence[float]
    ) -> list[float]:
        """The torque each servo applies now [N·m], after the torque-speed envelope."""
        full = self._full_torque_speed
        if max(vel_rad_s) <= full and min(vel_rad_s) >= -full:  # the common case: one pass
            return [
                lo if (x := kp * (t - q) - kd * v) < lo else (hi if x > hi else x)
                for kp, kd, lo, hi, t, q, v in zip(
                    self._kp,
                    self._kd,
                    self._neg_lim,
                    self._lim,
                    target_rad,
                    pos_rad,
                    vel_rad_s,
                    strict=True,
                )
            ]
        tau = [
            kp * (t - q) - kd * v
            for kp, kd, t, q, v in zip(
                self._kp, self._kd, target_rad, pos_rad, vel_rad_s, strict=True
            )
        ]
        return self._envelope(tau, vel_rad_s)

    def limit_list(self, tau_nm: Sequence[float], vel_rad_s: Sequence[float]) -> list[float]:
        """Clip ``tau_nm`` to the envelope at joint speeds ``vel_rad_s``."""
        full = self._full_torque_speed
        if max(vel_rad_s) <= full and min(vel_rad_s) >= -full:  # the common case
            return [
                lo if x < lo else (hi if x > hi else x)
                for x, lo, hi in zip(tau_nm, self._neg_lim, self._lim, strict=True)
            ]
        return self._envelope(tau_nm, vel_rad_s)

    def _envelope(self, tau_nm: Sequence[float], vel_rad_s: Sequence[float]) -> list[float]:
        """The speed envelope, for every joint (some joint is above the full-torque speed)."""
        out = []
        v_max = self.speed_limit_rad_s
        for x, v, lim in zip(tau_nm, vel_rad_s, self._lim, strict=True):
            margin = (1.0 - abs(v) / v_max) / SPEED_RAMP
            if margin >= 1.0:  # the full limit both ways
                out.append(-lim if x < -lim else (lim if x > lim else x))
                continue
            available = lim * (0.0 if margin < 0.0 else margin)
            if v >= 0.0:
                out.append(-lim if x < -lim else (available if x > available else x))
            else:
                out.append(-available if x < -available else (lim if x > lim else x))
        return out

    def torque_nm(
        self, target_rad: FloatArray, pos_rad: FloatArray, vel_rad_s: FloatArray
    ) -> FloatArray:
        """``torques`` on arrays."""
        return np.array(
            self.torques(_floats(target_rad), _floats(pos_rad), _floats(vel_rad_s)),
            dtype=np.float64,
        )

    def limit(self, tau_nm: FloatArray, vel_rad_s: FloatArray) -> FloatArray:
        """``limit_list`` on arrays."""
        return np.array(self.limit_list(_floats(tau_nm), _floats(vel_rad_s)), dtype=np.float64)


def _floats(a: npt.ArrayLike) -> list[float]:
    out: list[float] = np.asarray(a, dtype=np.float64).ravel().tolist()
    return out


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
