"""External pushes on the base: validated against ``sim.push`` limits, then applied step by step.

A push is a constant world-frame force at the base's centre of mass (the base link origin) for
the physics steps ``[start, start + duration)``. Times are converted to whole physics steps once,
on acceptance, so application is exact and deterministic. A push outside the limits, in the
past, too far ahead, or overlapping an accepted one is REFUSED with the reason (never clipped):
the caller asked for a specific disturbance and must know it did not happen. So is one beyond
the flood bounds (``sim.push.max_pending`` accepted pushes not over yet, ``max_per_s`` accepted
in any second of sim time; they bound what comes over the bus, not the scenario's own pushes
from the config): the schedule stays short, so a flood of requests costs the plant
only their validation, never a longer lookup per physics step; and while the bounds refuse
every request (``flood_clear_step``), the plant refuses those on the ``disturbance/push`` topic
before reading them (a ``push_request`` query is still read and answered).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from shared.config.scenario import PushSpec
from shared.config.sim import PushLimits
from shared.messages import Push, PushAck

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class ScheduledPush:
    """An accepted push, in physics steps: active for ``start_step <= step < end_step``."""

    push_id: str
    force_world_n: tuple[float, float, float]
    start_step: int
    end_step: int


class PushSchedule:
    """Accepted pushes of the current episode; answers the force acting at a physics step."""

    def __init__(self, limits: PushLimits, physics_hz: int) -> None:
        """Empty schedule with ``limits``, for a plant stepping at ``physics_hz``."""
        self.limits = limits
        self.physics_hz = physics_hz
        self.pushes: list[ScheduledPush] = []
        self._counter = 0
        self._accepted_at: deque[int] = deque()  # physics steps of the latest acceptances
        self.refused = 0  # requests refused since the plant started
        # active_force's last answer and the steps [lo, hi) over which it holds
        self._span: tuple[int, int, tuple[float, float, float] | None] = (0, 0, None)

    def clear(self) -> None:
        """Forget every push (episode reset)."""
        self.pushes.clear()
        self._accepted_at.clear()
        self._span = (0, 0, None)

    def request(self, push: Push, now_step: int, *, flood_bounds: bool = True) -> PushAck:
        """Validate ``push`` at physics step ``now_step``; schedule it or say why not.

        ``flood_bounds`` False (the scenario's own pushes, from the config): only the limits of
        one push apply, and it does not count towards ``max_per_s``."""
        self._counter += 1
        push_id = push.push_id or f"push-{self._counter}"
        now_s = now_step / self.physics_hz
        start_s = now_s if push.start_s is None else push.start_s
        reason = self._refusal(push, start_s, now_s)
        if not reason and flood_bounds:
            reason = self._flood(now_step)
        start_step = end_step = 0
        if not reason:  # within the limits: finite, so whole steps
            start_step = round(start_s * self.physics_hz)
            end_step = start_step + max(1, round(push.duration_s * self.physics_hz))
            clash = next(
                (p for p in self.pushes if start_step < p.end_step and p.start_step < end_step),
                None,
            )
            if clash is not None:
                reason = f"overlaps accepted push {clash.push_id!r}; pushes do not stack"
        if reason:
            self.refused += 1
            return PushAck(push_id=push_id, accepted=False, reason=reason, start_s=start_s)
        if flood_bounds:
            self._accepted_at.append(now_step)
        force = (
            float(push.force_world_n[0]),
            float(push.force_world_n[1]),
            float(push.force_world_n[2]),
        )
        self.pushes.append(ScheduledPush(push_id, force, start_step, end_step))
        self._span = (0, 0, None)
        return PushAck(push_id=push_id, accepted=True, start_s=start_step / self.physics_hz)

    def _flood(self, now_step: int) -> str:
        """Why the flood bounds refuse a push at ``now_step`` ("" when they do not)."""
        lim = self.limits
        pending = sum(p.end_step > now_step for p in self.pushes)
        if pending >= lim.max_pending:
            return f"{pending} pushes pending, the limit is {lim.max_pending} (sim.push)"
        window = self._accepted_at
        while window and window[0] <= now_step - self.physics_hz:
            window.popleft()
        if len(window) >= lim.max_per_s:
            return f"{len(window)} pushes accepted in the last second, the limit is {lim.max_per_s}"
        return ""

    def flood_clear_step(self, now_step: int) -> int:
        """The first physics step from ``now_step`` on at which the flood bounds may admit a
        push again (``now_step`` when they admit one now): until then every request over the
        bus is refused whatever it holds, so it need not be read."""
        lim = self.limits
        clear = now_step
        ends = sorted(p.end_step for p in self.pushes if p.end_step > now_step)
        if len(ends) >= lim.max_pending:  # the soonest end that brings them below the limit
            clear = max(clear, ends[len(ends) - lim.max_pending])
        window = [s for s in self._accepted_at if s > now_step - self.physics_hz]
        if len(window) >= lim.max_per_s:  # the acceptance that must leave the last second
            clear = max(clear, window[len(window) - lim.max_per_s] + self.physics_hz)
        return clear

    def _refusal(self, push: Push, start_s: float, now_s: float) -> str:
        force = math.sqrt(sum(f * f for f in push.force_world_n))
        lim = self.limits
        if force > lim.max_force_n:
            return f"force {force:.3g} N is above the limit {lim.max_force_n:g} N (sim.push)"
        if push.duration_s > lim.max_duration_s:
            return (
                f"duration {push.duration_s:.3g} s is above the limit "
                f"{lim.max_duration_s:g} s (sim.push)"
            )
        if start_s < now_s - 0.5 / self.physics_hz:
            return f"start {start_s:.4f} s is in the past (sim time is {now_s:.4f} s)"
        if start_s > now_s + lim.max_lead_s:
            return f"start {start_s:.4f} s is more than {lim.max_lead_s:g} s ahead of {now_s:.4f} s"
        return ""

    def schedule_scenario(self, specs: tuple[PushSpec, ...]) -> None:
        """Accept a scenario's pushes at step 0; raise ValueError naming the first refused one."""
        for i, spec in enumerate(specs):
            push = Push(
                force_world_n=spec.force_n,
                duration_s=spec.duration_s,
                start_s=spec.start_s,
                push_id=f"scenario-{i}",
            )
            ack = self.request(push, 0, flood_bounds=False)
            if not ack.accepted:
                raise ValueError(f"scenario.pushes[{i}] refused: {ack.reason}")

    def active_force(self, step: int) -> tuple[float, float, float] | None:
        """World-frame push force acting during physics step ``step``; None when none acts.

        The plant asks every physics step; the answer is kept with the steps over which it
        holds, so the pushes are scanned only when one starts or ends.
        """
        lo, hi, force = self._span
        if lo <= step < hi:
            return force
        force, lo, hi = None, -(2**62), 2**62
        for p in self.pushes:
            if p.start_step <= step < p.end_step:
                force, lo, hi = p.force_world_n, p.start_step, p.end_step
                break
            if p.end_step <= step:
                lo = max(lo, p.end_step)
            elif p.start_step > step:
                hi = min(hi, p.start_step)
        self._span = (lo, hi, force)
        return force

    def force_at(self, step: int) -> FloatArray:
        """(3,) world-frame push force acting during physics step ``step`` (zero when none)."""
        force = self.active_force(step)
        return np.zeros(3) if force is None else np.array(force, dtype=np.float64)

    def drop_finished(self, step: int) -> None:
        """Forget pushes that ended before ``step`` (keeps the lookups short)."""
        if any(p.end_step <= step for p in self.pushes):
            self.pushes = [p for p in self.pushes if p.end_step > step]
