"""Reading a rerun file back with rerun's own chunk API, for the tests of what is logged."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import rerun as rr

Rows = list[tuple[int | None, list[Any]]]  # (time on the timeline in ns, or None: static; value)


def read_rrd(path: Path, timeline: str = "sim") -> dict[str, dict[str, Rows]]:
    """Entity path -> component column -> rows, ``(time_ns, batch)`` sorted by time."""
    out: dict[str, dict[str, Rows]] = defaultdict(lambda: defaultdict(list))
    for chunk in rr.chunk.RrdReader(path).stream():
        batch = chunk.to_record_batch()
        names = batch.schema.names
        times: list[int | None]
        if chunk.is_static:
            times = [None] * batch.num_rows
        else:
            if timeline not in names:
                continue
            times = [int(v) for v in batch.column(timeline).cast("int64").to_pylist()]
        for name in names:
            if ":" not in name:
                continue  # row ids and timelines
            out[chunk.entity_path][name].extend(
                zip(times, batch.column(name).to_pylist(), strict=True)
            )
    for columns in out.values():
        for rows in columns.values():
            rows.sort(key=lambda r: -1 if r[0] is None else r[0])
    return out


def scalars(rows: Rows) -> tuple[np.ndarray, np.ndarray]:
    """Times [ns] and values of a ``Scalars:scalars`` column (one value per row)."""
    t = np.array([r[0] for r in rows], dtype=np.int64)
    v = np.array([r[1][0] for r in rows], dtype=np.float64)
    return t, v


def ns(t_s: npt.ArrayLike) -> npt.NDArray[np.int64]:
    """Seconds as the nanoseconds rerun stores a duration timeline in."""
    return np.round(np.asarray(t_s, dtype=np.float64) * 1e9).astype(np.int64)
