"""Reading thrustwalk MCAP recordings, and recovering a truncated one.

Readers stream the file in write order (= receive order) with mcap's ``NonSeekingReader``,
which also reads truncated files up to the last complete record; :func:`recover` rewrites
such a file into a clean, indexed one with the same metadata records.
"""

from __future__ import annotations

import struct
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TypeVar

import msgspec
from mcap.exceptions import EndOfFile, McapError
from mcap.reader import NonSeekingReader
from mcap.records import Attachment, Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import MCAP0_MAGIC

from shared.mcap_io import DEFAULT_ZSTD_LEVEL, McapFileWriter
from shared.messages import Msg
from shared.topics import Topic, topic_for_key

M = TypeVar("M", bound=Msg)


class TruncatedRecordingError(McapError):
    """A recording ends without its footer (its writer was killed): run ``thrustwalk recover``."""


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
