"""The one module that writes and reads thrustwalk MCAP recordings.

A recording is an MCAP file with one channel per concrete Zenoh key (``thrustwalk/husky/state``),
message encoding ``json`` (the bus payload, verbatim) and, for every key that
:func:`shared.topics.topic_for_key` knows, a ``jsonschema`` schema generated from the message
type with ``msgspec.json.schema``, so Foxglove opens a file as is. Chunks are zstd-compressed
(level ``zstd_level``) and closed at least every ``flush_s`` seconds, so a writer killed with
SIGKILL loses at most the chunk in progress; :func:`recover` rewrites such a footer-less file
into a clean, indexed, chunked one with the same metadata records.

A recording may be rotated into several files (:class:`RotatingWriter`): each message is in
exactly one of them, every file carries the recording's metadata plus a ``recording_file``
record (its index and the previous file's name), and a key's message sequence numbers run on
across the files (0, 1, 2, ... over the whole recording), so a reader can check that nothing was
lost or repeated at a boundary. ``max_total_bytes`` deletes the oldest complete files.

Readers stream the file in write order (= receive order) with mcap's ``NonSeekingReader``,
which also reads truncated files up to the last complete record.
"""

from __future__ import annotations

import json
import logging
import struct
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any, TypeVar

import mcap.writer
import msgspec
import zstandard
from mcap.exceptions import EndOfFile, McapError
from mcap.reader import NonSeekingReader
from mcap.records import Attachment, Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import MCAP0_MAGIC, CompressionType, Writer

from shared.messages import Msg
from shared.topics import Topic, topic_for_key

M = TypeVar("M", bound=Msg)
log = logging.getLogger(__name__)

MESSAGE_ENCODING = "json"
SCHEMA_ENCODING = "jsonschema"
SCHEMA_PREFIX = "thrustwalk."
LIBRARY = "thrustwalk"
FILE_METADATA = "recording_file"  # per-file metadata record of a rotated recording
DEFAULT_ZSTD_LEVEL = 1
_SEQUENCE_MASK = 0xFFFFFFFF  # MCAP sequence numbers are uint32 (wraps after 99 days at 500 Hz)


class _LeveledZstd:
    """What ``mcap.writer`` calls for a zstd chunk (``zstandard.compress(data)``), at a level.

    mcap 1.6's ``Writer`` compresses with zstd's default level 3 and takes no level. This
    stand-in for the ``zstandard`` module inside ``mcap.writer`` compresses at ``level``
    (one per process: the last :class:`McapFileWriter` opened sets it), with one reused
    compressor (not thread-safe, as the writers are not).
    """

    def __init__(self) -> None:
        self.level = DEFAULT_ZSTD_LEVEL
        self._compressor = zstandard.ZstdCompressor(level=self.level)

    def set_level(self, level: int) -> None:
        if level != self.level:
            self.level = level
            self._compressor = zstandard.ZstdCompressor(level=level)

    def compress(self, data: bytes) -> bytes:
        return self._compressor.compress(data)


_ZSTD = _LeveledZstd()
mcap.writer.zstandard = _ZSTD  # type: ignore[attr-defined,assignment]


class _CountingStream:
    """A binary file that counts what was written, so the size costs no ``tell`` syscall."""

    def __init__(self, raw: IO[bytes]) -> None:
        self._raw = raw
        self.count = 0

    def write(self, data: bytes) -> int:
        self.count += len(data)
        return self._raw.write(data)

    def tell(self) -> int:
        return self.count

    def flush(self) -> None:
        self._raw.flush()

    def close(self) -> None:
        self._raw.close()


class TruncatedRecordingError(McapError):
    """A recording ends without its footer (its writer was killed): run ``thrustwalk recover``."""


def _inline_root(schema: dict[str, Any]) -> dict[str, Any]:
    """Replace msgspec's top-level ``$ref`` by the definition it names (simpler for viewers)."""
    ref = schema.get("$ref")
    defs: dict[str, Any] = dict(schema.get("$defs", {}))
    if not isinstance(ref, str) or not ref.startswith("#/$defs/"):
        return schema
    root = dict(defs.pop(ref.removeprefix("#/$defs/")))
    if defs:
        root["$defs"] = defs
    return root


def schema_for(msg_type: type[Msg]) -> bytes:
    """The JSON schema of ``msg_type`` as registered in a recording."""
    return json.dumps(_inline_root(msgspec.json.schema(msg_type)), sort_keys=True).encode()


class McapFileWriter:
    """One MCAP file: a channel per key, schemas from the topic table, zstd chunks.

    Not thread-safe: one thread (the recorder's writer thread) owns it.
    """

    def __init__(
        self,
        path: Path,
        *,
        chunk_size_bytes: int = 1 << 20,
        metadata: dict[str, dict[str, str]] | None = None,
        zstd_level: int = DEFAULT_ZSTD_LEVEL,
    ) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        self.path = path
        _ZSTD.set_level(zstd_level)
        self._stream = _CountingStream(path.open("wb"))
        self._writer = Writer(
            self._stream,  # type: ignore[arg-type]  # write/tell/flush: all mcap calls
            chunk_size=chunk_size_bytes,
            compression=CompressionType.ZSTD,
        )
        self._writer.start(profile="", library=LIBRARY)
        self._channels: dict[str, int] = {}
        self._schemas: dict[str, int] = {}
        self.counts: dict[str, int] = {}
        self.messages = 0
        self.flushed_messages = 0  # messages in chunks handed to the OS
        self.first_log_time_ns: int | None = None
        for name, data in (metadata or {}).items():
            self._writer.add_metadata(name, data)

    def _schema_id(self, name: str, encoding: str, data: bytes) -> int:
        if name not in self._schemas:
            self._schemas[name] = self._writer.register_schema(name, encoding, data)
        return self._schemas[name]

    def _channel_id(self, key: str) -> int:
        topic = topic_for_key(key)
        schema_id = 0  # no schema: a key outside the topic table is still kept, verbatim
        if topic is not None:
            msg_type = topic.msg_type
            name = SCHEMA_PREFIX + msg_type.__name__
            schema_id = self._schema_id(name, SCHEMA_ENCODING, schema_for(msg_type))
        return self.add_channel(key, schema_id)

    def add_channel(self, key: str, schema_id: int) -> int:
        """Register the channel for ``key`` (normally implicit in :meth:`write`)."""
        cid = self._writer.register_channel(key, MESSAGE_ENCODING, schema_id)
        self._channels[key] = cid
        return cid

    def add_schema(self, name: str, encoding: str, data: bytes) -> int:
        """Register a schema by name (for :func:`recover`, which copies the original ones)."""
        return self._schema_id(name, encoding, data)

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """Write one metadata record (closes the chunk in progress)."""
        self._writer.add_metadata(name, data)

    def add_attachment(self, attachment: Attachment) -> None:
        """Copy one attachment record (for :func:`recover`)."""
        self._writer.add_attachment(
            attachment.create_time,
            attachment.log_time,
            attachment.name,
            attachment.media_type,
            attachment.data,
        )

    def write(
        self, key: str, log_time_ns: int, payload: bytes, sequence: int | None = None
    ) -> None:
        """Append one message; log time and publish time are both ``log_time_ns``.

        ``sequence``: the message's sequence number (default: its index on ``key`` in this file).
        """
        cid = self._channels.get(key)
        if cid is None:
            cid = self._channel_id(key)
        n = self.counts.get(key, 0)
        self._writer.add_message(
            cid, log_time_ns, payload, log_time_ns, n if sequence is None else sequence
        )
        self.counts[key] = n + 1
        self.messages += 1
        if self.first_log_time_ns is None:
            self.first_log_time_ns = log_time_ns

    def flush(self) -> None:
        """Close the chunk in progress and hand it to the OS (what a SIGKILL cannot take)."""
        self._writer.flush()  # type: ignore[no-untyped-call]
        self.flushed_messages = self.messages

    @property
    def bytes_written(self) -> int:
        """Bytes in the file so far (completed chunks)."""
        return self._stream.count

    def close(self) -> None:
        """Write the summary and footer, and close the file."""
        self._writer.finish()  # type: ignore[no-untyped-call]
        self._stream.close()
        self.flushed_messages = self.messages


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
        f.write(key, log_time_ns, payload, seq & _SEQUENCE_MASK)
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


# -- reading --------------------------------------------------------------------------------


@dataclass(frozen=True)
class RawRecord:
    """One recorded message: the schema and channel it belongs to, and its payload."""

    key: str
    log_time_ns: int
    payload: bytes
    schema_name: str
    schema_encoding: str
    schema_data: bytes


def is_complete(path: Path) -> bool:
    """Whether ``path`` is a finished MCAP file (starts and ends with the magic).

    A writer killed before it wrote the summary and footer leaves a file without the trailing
    magic; checking the two ends costs two small reads, not a parse.
    """
    try:
        with path.open("rb") as f:
            head = f.read(len(MCAP0_MAGIC))
            if f.seek(0, 2) < 2 * len(MCAP0_MAGIC):
                return False
            f.seek(-len(MCAP0_MAGIC), 2)
            return head == MCAP0_MAGIC and f.read(len(MCAP0_MAGIC)) == MCAP0_MAGIC
    except OSError:
        return False


def iter_records(path: Path, *, allow_truncated: bool = False) -> Iterator[RawRecord]:
    """Every message of ``path`` in file (= receive) order, with its schema.

    A file whose writer was killed ends without a footer: with ``allow_truncated`` its complete
    chunks are read and the rest ignored; otherwise :class:`TruncatedRecordingError` is raised
    once the complete part has been read.
    """
    with path.open("rb") as stream:
        reader = NonSeekingReader(stream)
        it = reader.iter_messages(log_time_order=False)
        while True:
            try:
                schema, channel, message = next(it)
            except StopIteration:
                return
            except (EndOfFile, McapError, struct.error) as err:  # cut mid-record
                if allow_truncated:
                    return
                raise TruncatedRecordingError(
                    f"{path}: ends without a footer ({type(err).__name__}); "
                    f"`thrustwalk recover {path}` rewrites the complete chunks"
                ) from err
            yield RawRecord(
                key=channel.topic,
                log_time_ns=message.log_time,
                payload=message.data,
                schema_name=schema.name if schema else "",
                schema_encoding=schema.encoding if schema else "",
                schema_data=schema.data if schema else b"",
            )


def iter_messages(
    path: Path, *, keys: Iterable[str] | None = None, allow_truncated: bool = False
) -> Iterator[tuple[str, int, bytes]]:
    """``(key, log_time_ns, payload)`` for every message (optionally only ``keys``)."""
    wanted = set(keys) if keys is not None else None
    for rec in iter_records(path, allow_truncated=allow_truncated):
        if wanted is None or rec.key in wanted:
            yield rec.key, rec.log_time_ns, rec.payload


def iter_typed(
    path: Path, topic: Topic[M], *, robot: str | None = None, allow_truncated: bool = False
) -> Iterator[tuple[int, M]]:
    """``(log_time_ns, message)`` for every message of ``topic`` (one robot, or any)."""
    decode = msgspec.json.Decoder(topic.msg_type).decode
    for key, t_ns, payload in iter_messages(path, allow_truncated=allow_truncated):
        found = topic_for_key(key)
        if found is None or found.template != topic.template:
            continue
        if robot is not None and key.split("/")[1] != robot:
            continue
        yield t_ns, decode(payload)


@dataclass(frozen=True)
class RecoverResult:
    """What :func:`recover` kept: messages and per-key counts, metadata record names, and
    whether the input was truncated."""

    messages: int
    counts: dict[str, int]
    truncated: bool
    metadata: tuple[str, ...] = ()


def recover(
    src: Path,
    dst: Path,
    *,
    chunk_size_bytes: int = 1 << 20,
    zstd_level: int = DEFAULT_ZSTD_LEVEL,
) -> RecoverResult:
    """Rewrite every complete record of ``src`` (e.g. SIGKILLed) into a clean, indexed ``dst``.

    The output is chunked (``chunk_size_bytes``, zstd) like a recording. Keys, schemas (copied,
    not regenerated), log times, sequence numbers, payloads, metadata records and attachments
    are kept as they were, in their order; a chunk cut off by the kill is what is lost.
    """
    if src.resolve() == dst.resolve():
        raise ValueError("recover writes a new file: --out must differ from the input")
    out = McapFileWriter(dst, chunk_size_bytes=chunk_size_bytes, zstd_level=zstd_level)
    truncated = False
    schemas: dict[int, Schema] = {}
    channels: dict[int, str] = {}  # input channel id -> key (registered in ``out``)
    metadata: list[str] = []
    try:
        with src.open("rb") as stream:
            records = StreamReader(stream).records
            while True:
                try:
                    record = next(records)
                except StopIteration:
                    break
                except (EndOfFile, McapError, struct.error):  # cut mid-record
                    truncated = True
                    break
                if isinstance(record, Message):
                    key = channels[record.channel_id]
                    out.write(key, record.log_time, record.data, record.sequence)
                elif isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel) and record.id not in channels:
                    sid = 0
                    schema = schemas.get(record.schema_id)
                    if schema is not None:
                        sid = out.add_schema(schema.name, schema.encoding, schema.data)
                    out.add_channel(record.topic, sid)
                    channels[record.id] = record.topic
                elif isinstance(record, Metadata):
                    out.add_metadata(record.name, dict(record.metadata))
                    metadata.append(record.name)
                elif isinstance(record, Attachment):
                    out.add_attachment(record)
    finally:
        out.close()
    return RecoverResult(
        messages=out.messages,
        counts=dict(out.counts),
        truncated=truncated,
        metadata=tuple(metadata),
    )
