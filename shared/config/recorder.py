"""The MCAP recorder (services/recorder)."""

from __future__ import annotations

from typing import Annotated

import msgspec

from shared.config.base import Config

NonNegative = Annotated[float, msgspec.Meta(ge=0.0)]


class RecorderConfig(Config, frozen=True, kw_only=True):
    """What to record and where, how often a chunk is closed, and when to start a new file.

    The file is ``path`` if set (``thrustwalk run --record FILE`` sets it), otherwise
    ``out_dir/name`` where ``name`` takes ``{robot}`` and strftime codes (local start time).
    Rotated files add ``_1``, ``_2``, ... before the suffix.
    """

    key_expr: str = "thrustwalk/**"
    out_dir: str = "recordings"
    name: str = "{robot}_%Y%m%d_%H%M%S.mcap"
    path: str = ""
    chunk_size_bytes: Annotated[int, msgspec.Meta(ge=1024)] = 1 << 20  # uncompressed
    flush_s: NonNegative = 1.0  # close a chunk at least this often: what a SIGKILL can lose
    rotate_bytes: Annotated[int, msgspec.Meta(ge=0)] = 1 << 30  # 0: never by size
    rotate_s: NonNegative = 0.0  # 0: never by time
    queue_size: Annotated[int, msgspec.Meta(ge=1)] = 100_000  # overflow is counted as drops
