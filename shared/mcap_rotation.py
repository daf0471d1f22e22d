"""A recording rotated into several MCAP files, and the retention bound over them.

Each message is in exactly one file (:class:`RotatingWriter`), every file carries the
recording's metadata plus a ``recording_file`` record (its index and the previous file's name),
and a key's message sequence numbers run on across the files (0, 1, 2, ... over the whole
recording), so a reader can check that nothing was lost or repeated at a boundary.
``max_total_bytes`` deletes the oldest complete files.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

from shared.mcap_io import DEFAULT_ZSTD_LEVEL, FILE_METADATA, SEQUENCE_MASK, McapFileWriter

log = logging.getLogger(__name__)


def retention_victims(kept: Sequence[tuple[Path, int]], current_bytes: int, max_total: int) -> int:
    """How many of the oldest ``kept`` files to delete so that they and the file being written
    (``current_bytes``) total at most ``max_total`` bytes (0: no limit).

    ``kept``: complete files with their sizes, oldest first. The file being written is never
    among them, so it may exceed the limit alone.
    """
    if max_total <= 0:
        return 0
    total = current_bytes + sum(size for _, size in kept)
    n = 0
    while n < len(kept) and total > max_total:
        total -= kept[n][1]
        n += 1
    return n


class RotatingWriter:
    """Writes a sequence of MCAP files, starting a new one past ``rotate_bytes`` or ``rotate_s``.

    ``path_for(index)`` names file ``index`` (0, 1, ...). A chunk is closed every ``flush_s``
    seconds of ``clock`` time, so at most that much is lost to a SIGKILL. 0 disables a limit.
    Rotation happens between two messages: each message is in exactly one file, and a key's
    sequence numbers continue from one file to the next. ``max_total_bytes`` (0: off) deletes
    the oldest complete files, ``retained`` (older recordings, oldest first) and then this
    writer's own closed ones, while they and the current file total more.
    Not thread-safe: one thread owns it.
    """

    def __init__(
        self,
        path_for: Callable[[int], Path],
        *,
        chunk_size_bytes: int = 1 << 20,
        flush_s: float = 1.0,
        rotate_bytes: int = 0,
        rotate_s: float = 0.0,
        metadata: dict[str, dict[str, str]] | None = None,
        zstd_level: int = DEFAULT_ZSTD_LEVEL,
        max_total_bytes: int = 0,
        retained: Iterable[Path] = (),
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.path_for = path_for
        self.chunk_size_bytes = chunk_size_bytes
        self.flush_s = flush_s
        self.rotate_bytes = rotate_bytes
        self.rotate_s = rotate_s
        self.metadata = metadata or {}
        self.zstd_level = zstd_level
        self.max_total_bytes = max_total_bytes
        self.clock = clock
        self.paths: list[Path] = []
        self.messages = 0
        self.sequences: dict[str, int] = {}  # next sequence number per key, over all files
        self.deleted_files = 0
        self.deleted_bytes = 0
        self._kept: list[tuple[Path, int]] = []  # complete files retention counts, oldest first
        for p in retained:
            try:
                self._kept.append((p, p.stat().st_size))
            except FileNotFoundError:
                continue  # gone since it was listed
        self._kept_bytes = sum(size for _, size in self._kept)
        self._file: McapFileWriter | None = None
        self._flushed_before = 0
        self._opened_at = 0.0
        self._flushed_at = 0.0

    def _open(self) -> McapFileWriter:
        index = len(self.paths)
        path = self.path_for(index)
        self._file = McapFileWriter(
            path,
            chunk_size_bytes=self.chunk_size_bytes,
            metadata=self.metadata,
            zstd_level=self.zstd_level,
        )
        previous = self.paths[-1].name if self.paths else ""
        self._file.add_metadata(FILE_METADATA, {"index": str(index), "previous": previous})
        self.paths.append(path)
        self._opened_at = self._flushed_at = self.clock()
        return self._file

    def write(self, key: str, log_time_ns: int, payload: bytes) -> None:
        """Append one message, then apply the flush, rotation and retention policies."""
        self.append(key, log_time_ns, payload)
        self.tick()

    def append(self, key: str, log_time_ns: int, payload: bytes) -> McapFileWriter:
        """Append one message to the current file (opened if needed), no policy applied."""
        f = self._file if self._file is not None else self._open()
        seq = self.sequences.get(key, 0)
        f.write(key, log_time_ns, payload, seq & SEQUENCE_MASK)
        self.sequences[key] = seq + 1
        self.messages += 1
        return f

    def tick(self) -> None:
        """Apply the flush, rotation and retention policies (also call it when idle)."""
        f = self._file
        if f is None:
            return
        now = self.clock()
        if (self.rotate_bytes and f.bytes_written >= self.rotate_bytes) or (
            self.rotate_s and now - self._opened_at >= self.rotate_s
        ):
            self._close_file()
        elif self.flush_s and now - self._flushed_at >= self.flush_s:
            f.flush()
            self._flushed_at = now
        if self.max_total_bytes and self._kept:
            current = self._file.bytes_written if self._file is not None else 0
            if current + self._kept_bytes > self.max_total_bytes:
                self._delete_oldest(current)

    def _delete_oldest(self, current_bytes: int) -> None:
        n = retention_victims(self._kept, current_bytes, self.max_total_bytes)
        for path, size in self._kept[:n]:
            try:
                path.unlink()
            except FileNotFoundError:
                pass  # already gone: nothing left to count
            except OSError as err:  # kept on disk, no longer counted (never retried)
                log.warning("retention: could not delete %s (%s)", path, err)
                continue
            else:
                self.deleted_files += 1
                self.deleted_bytes += size
                log.info("retention: deleted %s (%d bytes)", path, size)
        del self._kept[:n]
        self._kept_bytes = sum(size for _, size in self._kept)

    @property
    def current_path(self) -> Path | None:
        """The file being written (None between a rotation and the next message)."""
        return self._file.path if self._file is not None else None

    @property
    def kept_bytes(self) -> int:
        """Bytes of the complete files retention counts, plus the file being written."""
        return self._kept_bytes + (self._file.bytes_written if self._file is not None else 0)

    @property
    def flushed_messages(self) -> int:
        """Messages in complete chunks on disk, over all files."""
        return self._flushed_before + (self._file.flushed_messages if self._file else 0)

    def _close_file(self) -> None:
        if self._file is not None:
            self._file.close()
            self._flushed_before += self._file.messages
            size = self._file.bytes_written
            self._kept.append((self._file.path, size))
            self._kept_bytes += size
            self._file = None

    def close(self) -> None:
        """Finish the current file (a writer that never wrote leaves no file)."""
        self._close_file()
