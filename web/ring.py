"""A fixed-size ring of float rows with a time column, for the dashboard's live charts.

Zenoh callbacks append (a few microseconds, under a lock); the render thread copies out the
last ``window_s`` seconds. Memory is bounded by construction: old rows are overwritten.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


class Ring:
    """``capacity`` rows of ``width`` floats; column 0 is the time in seconds (non-decreasing)."""

    def __init__(self, capacity: int, width: int) -> None:
        if capacity < 2 or width < 1:
            raise ValueError("a ring needs capacity >= 2 and width >= 1")
        self._data = np.full((capacity, width), np.nan)
        self._lock = threading.Lock()
        self._next = 0  # index of the next write
        self._size = 0
        self.width = width

    def append(self, row: Sequence[float]) -> None:
        """Store one row (its length must be ``width``). A time going backwards clears the ring:
        the plant was reset or a replay restarted, and old samples would fold the x axis."""
        with self._lock:
            if self._size and row[0] < self._data[(self._next - 1) % len(self._data), 0]:
                self._size = 0
            self._data[self._next] = row
            self._next = (self._next + 1) % len(self._data)
            self._size = min(self._size + 1, len(self._data))

    def clear(self) -> None:
        """Forget every row."""
        with self._lock:
            self._size = 0

    def __len__(self) -> int:
        with self._lock:
            return self._size

    def last(self, window_s: float, max_points: int = 0) -> FloatArray:
        """A copy of the rows within ``window_s`` of the newest, oldest first, shape (n, width).

        With ``max_points`` > 0 the rows are strided down to at most that many (the newest kept).
        """
        with self._lock:
            n, cap = self._size, len(self._data)
            start = (self._next - n) % cap
            idx = (start + np.arange(n)) % cap
            rows = self._data[idx]
        if n == 0:
            return rows
        keep = rows[:, 0] >= rows[-1, 0] - window_s
        rows = rows[keep]
        if max_points > 0 and len(rows) > max_points:
            stride = -(-len(rows) // max_points)
            rows = rows[(len(rows) - 1) % stride :: stride]
        out: FloatArray = rows
        return out
