"""The one module that writes thrustwalk MCAP recordings (``shared.mcap_read`` reads them,
``shared.mcap_rotation`` splits a recording into files).

A recording is an MCAP file with one channel per concrete Zenoh key (``thrustwalk/husky/state``),
message encoding ``json`` (the bus payload, verbatim) and, for every key that
:func:`shared.topics.topic_for_key` knows, a ``jsonschema`` schema generated from the message
type with ``msgspec.json.schema``, so Foxglove opens a file as is. Chunks are zstd-compressed
(level ``zstd_level``) and closed at least every ``flush_s`` seconds, so a writer killed with
SIGKILL loses at most the chunk in progress; :func:`shared.mcap_read.recover` rewrites such a
footer-less file into a clean, indexed, chunked one with the same metadata records.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import IO, Any

import mcap.writer
import msgspec
import zstandard
from mcap.records import Attachment
from mcap.writer import CompressionType, Writer

from shared.messages import Msg
from shared.topics import topic_for_key

MESSAGE_ENCODING = "json"
SCHEMA_ENCODING = "jsonschema"
SCHEMA_PREFIX = "thrustwalk."
LIBRARY = "thrustwalk"
FILE_METADATA = "recording_file"  # per-file metadata record of a rotated recording
DEFAULT_ZSTD_LEVEL = 1
SEQUENCE_MASK = 0xFFFFFFFF  # MCAP sequence numbers are uint32 (wraps after 99 days at 500 Hz)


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
