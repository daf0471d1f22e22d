"""Rolling timing statistics for the runtime's Health and for ``thrustwalk bench``."""

from __future__ import annotations

import threading
from collections import deque

import numpy as np


def percentiles_us(
    samples_s: list[float] | np.ndarray, qs: tuple[float, ...] = (50, 99)
) -> dict[str, float]:
    """Percentiles of durations in seconds, returned in microseconds as ``{"p50": .., "p99": ..}``."""
    arr = np.asarray(samples_s, dtype=np.float64) * 1e6
    if arr.size == 0:
        return {f"p{int(q)}": 0.0 for q in qs}
    return {f"p{int(q)}": round(float(np.percentile(arr, q)), 2) for q in qs}


class HandlerStats:
    """Handler durations (last ``window`` samples) and a handled-message count; thread-safe."""

    def __init__(self, window: int = 2000) -> None:
        self._lock = threading.Lock()
        self._durations_s: deque[float] = deque(maxlen=window)
        self.handled = 0

    def record(self, duration_s: float) -> None:
        """Add one handled message that took ``duration_s``."""
        with self._lock:
            self._durations_s.append(duration_s)
            self.handled += 1

    def record_batch(self, duration_s: float, count: int) -> None:
        """Add ``count`` messages handled together in ``duration_s`` (one sample: their mean)."""
        if count <= 0:
            return
        with self._lock:
            self._durations_s.append(duration_s / count)
            self.handled += count

    def summary(self) -> tuple[int, float, float]:
        """(handled so far, p50 µs, p99 µs)."""
        with self._lock:
            samples = list(self._durations_s)
            handled = self.handled
        pct = percentiles_us(samples)
        return handled, pct["p50"], pct["p99"]


class MissWindow:
    """Deadline misses of a fixed-rate loop over the last ``window_s`` seconds; thread-safe.

    The loop calls :meth:`add` only when ticks missed (nothing on time, so the hot path pays
    nothing); :meth:`rate` divides the misses in the window by the ticks due in it,
    ``window_s * rate_hz``, which is what the clock asked for whether or not the loop kept up.
    Before a whole window has passed the rate is therefore a lower bound (a slow start is not
    reported as a burst).
    """

    def __init__(self, window_s: float, rate_hz: float) -> None:
        if window_s <= 0 or rate_hz <= 0:
            raise ValueError("a miss window needs window_s > 0 and rate_hz > 0")
        self.window_s = window_s
        self._due = window_s * rate_hz
        self._lock = threading.Lock()
        self._events: deque[tuple[float, int, int]] = deque()  # (time s, late, skipped)

    def add(self, now_s: float, late: int, skipped: int) -> None:
        """``late`` ticks stepped more than a period late and ``skipped`` ticks at ``now_s``."""
        with self._lock:
            self._events.append((now_s, late, skipped))
            self._trim(now_s)

    def _trim(self, now_s: float) -> None:
        start = now_s - self.window_s
        while self._events and self._events[0][0] <= start:
            self._events.popleft()

    def counts(self, now_s: float) -> tuple[int, int]:
        """(late, skipped) ticks within the window ending at ``now_s``."""
        with self._lock:
            self._trim(now_s)
            return sum(e[1] for e in self._events), sum(e[2] for e in self._events)

    def rate(self, now_s: float) -> float:
        """Missed ticks (late + skipped) over ticks due, within the window ending at ``now_s``."""
        late, skipped = self.counts(now_s)
        return (late + skipped) / self._due

    def clear(self) -> None:
        """Forget every miss (e.g. after a reset)."""
        with self._lock:
            self._events.clear()
