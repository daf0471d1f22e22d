"""The e-stop's controlled stop: its phases, the joint-target ramps and the e-stop pose.

The e-stop is a controlled stop (``sim.safety``, :class:`EStopPhase`): on engagement thrust is
0 at once and every command held is forgotten; the joint targets ramp from the targets at
engagement to the e-stop pose (:func:`estop_pose`, every foot down) along a smoothstep
``s = 3x² - 2x³`` over ``estop_ramp_s`` (stretched so that no target moves faster than
``estop_max_joint_speed_rad_s``; a smoothstep's peak speed is 1.5x its mean) and hold it. A
release is explicit and returns through the stand pose: from another e-stop pose the targets
first ramp to the stand pose the same way; then ``Selection.estop`` goes false, the inbox
holds the stand pose until the controllers' commands answer a state that reported the
release, and ramps from the stand pose to those commands over ``estop_resume_s``. A plant that
has taken no joint command since its reset holds its pose instead of ramping (nothing moved
it; on hardware that is the pose the legs woke up in).

Ramps count ticks, not seconds, so lockstep stays deterministic; the plant's command inbox
(:class:`shared.inbox.CommandInbox`) runs them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from shared.config.sim import SafetyConfig

if TYPE_CHECKING:
    from shared.robot import RobotModel

FloatArray = npt.NDArray[np.float64]

_POSE_ITERS = 30
_POSE_TOL_M = 1e-9


class EStopPhase(Enum):
    """Where the e-stop is; the value is how the plant's health says it."""

    OFF = "off"  # released and done: the controllers' commands are applied
    RAMPING = "ramping to the e-stop pose"  # engaged
    HOLDING = "holding the e-stop pose"  # engaged
    RETURNING = "returning to the stand pose"  # released, from a pose other than the stand
    WAITING = "holding the stand pose until the controllers' commands resume"  # released
    RESUMING = "ramping to the controllers' commands"  # released


#: The phases in the order of the ``estop_phase`` health gauge.
ESTOP_PHASES = tuple(EStopPhase)
#: Phases in which the e-stop owns the joint targets (``Selection.estop``, thrust 0).
STOPPED_PHASES = frozenset({EStopPhase.RAMPING, EStopPhase.HOLDING, EStopPhase.RETURNING})


def smoothstep(x: float) -> float:
    """``3x² - 2x³`` on [0, 1]: 0 and 1 with zero slope at both ends, peak slope 1.5."""
    return x * x * (3.0 - 2.0 * x)


def ramp_ticks(start: FloatArray, end: FloatArray, min_ticks: int, max_step_rad: float) -> int:
    """Ticks of a smoothstep from ``start`` to ``end``: at least ``min_ticks``, and enough that
    no joint moves more than ``max_step_rad`` in one tick (peak step 1.5 x distance / ticks)."""
    distance = float(np.max(np.abs(end - start))) if len(start) else 0.0
    return max(min_ticks, 1, math.ceil(1.5 * distance / max_step_rad))


@dataclass
class Ramp:
    """Joint targets from ``start`` to ``end`` along a smoothstep of ``ticks`` ticks (``end``
    None: to the commands of each tick). Its first target is the one of the first ``select``."""

    start: FloatArray
    end: FloatArray | None
    ticks: int
    first_tick: int | None = None

    def at(self, tick: int, commanded: FloatArray) -> tuple[FloatArray, bool]:
        """The target for ``tick`` (``commanded``: where a ramp to the commands heads); done."""
        if self.first_tick is None:
            self.first_tick = tick
        end = commanded if self.end is None else self.end
        i = tick - self.first_tick + 1
        if i >= self.ticks:
            return (end if self.end is None else end.copy()), True
        return self.start + smoothstep(i / self.ticks) * (end - self.start), False


def estop_pose(model: RobotModel, stand_rad: FloatArray, safety: SafetyConfig) -> FloatArray:
    """The joint angles of the e-stop pose ``safety.estop_pose`` / ``estop_crouch_m``.

    ``stand``: the stand pose. ``centred``: its feet moved fore-aft onto the hips' rectangle
    centred on the CoM of the stand pose (the footprint the gait walks on, ``services.gait``),
    at the same width. ``estop_crouch_m`` raises every foot by that much in the body frame.
    Solved per leg by Newton's method on the foot positions; ValueError if out of reach.
    """
    stand = np.array(stand_rad, dtype=np.float64)
    feet = model.foot_positions_body(stand)
    target = feet.copy()
    if safety.estop_pose == "centred":
        hips_x = model.hip_positions_body[:, 0]
        target[:, 0] = hips_x - hips_x.mean() + float(model.com_body(stand)[0])
    target[:, 2] += safety.estop_crouch_m
    q = stand.copy()
    for _ in range(_POSE_ITERS):
        err = target - model.foot_positions_body(q)
        if float(np.abs(err).max()) < _POSE_TOL_M:
            if ((q < model.joint_lower_rad) | (q > model.joint_upper_rad)).any():
                break
            return q
        jac = model.foot_jacobians_body(q)
        for leg in range(len(feet)):
            q[3 * leg : 3 * leg + 3] += np.linalg.solve(jac[leg], err[leg])
    raise ValueError(
        f"sim.safety: e-stop pose {safety.estop_pose!r} with a {safety.estop_crouch_m} m crouch "
        "is out of the legs' reach"
    )
