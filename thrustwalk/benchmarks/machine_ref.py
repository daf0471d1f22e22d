"""``machine_ref_us``: a fixed CPU workload timed in the same run as every other figure.

Machines (and the same machine under other load) differ by 2x or more, so a per-component time
alone cannot be compared across days. Every ``thrustwalk bench`` run also times this workload,
which looks like the control code's mix: small numpy calls on 3-, 4- and 12-vectors and 3x3
matrices (a rotation, an inverse, a cross product, a clip, a reduction), and a pure-Python loop
over floats, tuples and a dict (what building and reading a message does). Read a component's
figure as a ratio to ``machine_ref_us`` of the same run.

THE WORKLOAD IS FIXED: changing it breaks every comparison with earlier runs. ``VERSION`` names
it; a different workload must get a new version.
"""

from __future__ import annotations

import math
import time

import numpy as np

from shared.stats import percentiles_us

VERSION = 1
_WARMUP = 200


def _numpy_part(q: np.ndarray, m: np.ndarray, v: np.ndarray) -> float:
    """About twenty small numpy calls, as one control tick makes."""
    c, s = np.cos(q[:3]), np.sin(q[:3])
    rz = np.array([[c[2], -s[2], 0.0], [s[2], c[2], 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[c[1], 0.0, s[1]], [0.0, 1.0, 0.0], [-s[1], 0.0, c[1]]])
    rot = rz @ ry
    inv = np.linalg.inv(m + np.eye(3))
    w = inv @ (rot @ v)
    cross = np.cross(w, v)
    f = np.clip(q[:4] * 3.0, 0.0, 2.5)
    legs = q.reshape(4, 3) @ rot.T
    return float(np.abs(cross).max() + f.sum() + legs.sum() + np.dot(w, w))


def _python_part(values: tuple[float, ...]) -> float:
    """A loop over floats, tuples and a dict, like encoding or reading a message by hand."""
    acc = 0.0
    fields: dict[str, float] = {}
    for i in range(60):
        x = values[i % len(values)]
        y = x * 1.0001 + 0.5 * i
        fields[f"k{i % 8}"] = y
        acc += math.sqrt(abs(y)) if i % 3 else y * y
        pair = (x, y, acc)
        acc -= min(pair) * 1e-3
    return acc + sum(fields.values())


def workload() -> float:
    """One sample of the fixed workload (the return value keeps it from being optimised out)."""
    q = _Q
    return _numpy_part(q, _M, _V) + _python_part(_VALUES)


_Q = np.linspace(-0.6, 0.9, 12)
_M = np.array([[0.05, 0.01, 0.0], [0.01, 0.08, 0.002], [0.0, 0.002, 0.1]])
_V = np.array([0.3, -0.2, 9.81])
_VALUES = tuple(float(x) for x in np.linspace(-1.5, 2.5, 17))


def machine_ref_us(n: int = 2000) -> dict[str, float]:
    """p50/p99 [µs] of ``n`` samples of the workload (after a warm-up), with n and the version."""
    for _ in range(_WARMUP):
        workload()
    out: list[float] = []
    for _ in range(n):
        t0 = time.perf_counter()
        workload()
        out.append(time.perf_counter() - t0)
    return {**percentiles_us(out), "n": n, "version": VERSION}
