"""The MCAP recorder (services/recorder)."""

from __future__ import annotations

from typing import Annotated

import msgspec

from shared.config.base import Config

NonNegative = Annotated[float, msgspec.Meta(ge=0.0)]


class RecorderConfig(Config, frozen=True, kw_only=True):
    """What to record and where, how often a chunk is closed, when to start a new file, how
    much to keep, and how often the robot's frames are written for Foxglove.

    The file is ``path`` if set (``thrustwalk run --record FILE`` sets it), otherwise
    ``out_dir/name`` where ``name`` takes ``{robot}`` and strftime codes (local start time).
    Rotated files add ``_1``, ``_2``, ... before the suffix. ``max_total_bytes`` counts the
    complete recordings of this naming scheme in the recording's directory (with ``path``: this
    recorder's own files) and deletes the oldest while the total, the file being written
    included, exceeds it; the file being written is never deleted.
    """

    key_expr: str = "thrustwalk/**"
    out_dir: str = "recordings"
    name: str = "{robot}_%Y%m%d_%H%M%S.mcap"
    path: str = ""
    chunk_size_bytes: Annotated[int, msgspec.Meta(ge=1024)] = 1 << 20  # uncompressed [bytes]
    flush_s: NonNegative = 1.0  # close a chunk at least this often: what a SIGKILL can lose [s]
    rotate_bytes: Annotated[int, msgspec.Meta(ge=0)] = 1 << 30  # [bytes] 0: never by size
    rotate_s: NonNegative = 0.0  # [s] 0: never by time
    max_total_bytes: Annotated[int, msgspec.Meta(ge=0)] = 0  # [bytes] 0: keep every file
    # zstd level of the chunks: 1 compresses these JSON chunks ~3x faster than zstd's default 3
    # and slightly smaller (docs/recordings.md "Disk and CPU"); higher levels cost more CPU.
    zstd_level: Annotated[int, msgspec.Meta(ge=-7, le=22)] = 1
    # Foxglove frames (``thrustwalk/<robot>/tf``) per second of log time [Hz]: every state stays
    # recorded, frames go with the first state after each 1/tf_hz. 0: frames for every state.
    # 50 Hz plays smoothly in Foxglove's 3D panel and costs a tenth of the 500 Hz frames.
    tf_hz: NonNegative = 50.0
    queue_size: Annotated[int, msgspec.Meta(ge=1)] = 100_000  # overflow is counted as drops
