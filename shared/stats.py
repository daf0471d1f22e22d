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
