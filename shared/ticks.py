"""The lockstep tick protocol (DESIGN.md, ticks and clocks).

The plant publishes state(k) and then waits, with a timeout, until every command due at tick k
has arrived: joints from the gait every control tick, thrust from the MPC every
``control_per_mpc`` ticks. A missing reply is a ``LockstepTimeoutError`` that names the service.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

from shared.config.stack import RatesConfig


@dataclass(frozen=True)
class Due:
    """A command the plant waits for: its topic name, who sends it, and its period in ticks."""

    topic: str
    service: str
    every_ticks: int

    def due_at(self, tick: int) -> bool:
        """Whether this command is due at ``tick``."""
        return tick % self.every_ticks == 0


def schedule(rates: RatesConfig, services: tuple[str, ...] | list[str]) -> tuple[Due, ...]:
    """What the plant waits for, given which controllers run."""
    due: list[Due] = []
    if "gait" in services:
        due.append(Due("cmd/joints", "gait", 1))
    if "mpc" in services:
        due.append(Due("cmd/thrust", "mpc", rates.control_per_mpc))
    return tuple(due)


class LockstepTimeoutError(RuntimeError):
    """A command due at a tick did not arrive within the timeout."""

    def __init__(self, tick: int, missing: list[Due], timeout_s: float) -> None:
        names = ", ".join(f"{d.service} ({d.topic})" for d in missing)
        super().__init__(f"lockstep: no reply for tick {tick} from {names} within {timeout_s} s")
        self.tick = tick
        self.missing = missing


class TickBarrier:
    """Collects command arrivals by tick; the plant blocks on ``wait`` until tick k is complete."""

    def __init__(self, due: tuple[Due, ...]) -> None:
        self.due = due
        self._cond = threading.Condition()
        self._latest: dict[str, int] = {d.topic: -1 for d in due}

    def arrived(self, topic: str, tick: int) -> None:
        """Note that a command on ``topic`` answering ``tick`` has arrived."""
        with self._cond:
            if tick > self._latest.get(topic, -1):
                self._latest[topic] = tick
                self._cond.notify_all()

    def missing(self, tick: int) -> list[Due]:
        """The commands due at ``tick`` that have not arrived yet."""
        with self._cond:
            return [d for d in self.due if d.due_at(tick) and self._latest[d.topic] < tick]

    def wait(self, tick: int, timeout_s: float) -> list[Due]:
        """Block until all commands due at ``tick`` arrived or ``timeout_s`` passed; return missing."""
        with self._cond:
            self._cond.wait_for(
                lambda: all(self._latest[d.topic] >= tick for d in self.due if d.due_at(tick)),
                timeout=timeout_s,
            )
        return self.missing(tick)

    def reset(self) -> None:
        """Forget arrivals (after a plant reset, ticks restart at 0)."""
        with self._cond:
            for topic in self._latest:
                self._latest[topic] = -1
