"""MCAP integrity: find the first damaged byte of an MCAP file, read its summary safely, and read messages with
every chunk's CRC checked.

An MCAP file is ``magic, Header, data records (chunks, message indexes, metadata...), DataEnd, summary
section, Footer, magic``. The records are parsed with the ``mcap`` package's record classes
(:mod:`mcap.records`) and chunks are decompressed and CRC-checked with its
:func:`mcap.stream_reader.get_chunk_data_stream`; this module walks the records itself only to know the byte
offset of each one, and checks every record's length against the file size before reading it (so a corrupted length cannot ask for gigabytes: the
``MemoryError`` a damaged summary gave the ``mcap`` reader). What is checked:

* the magic at both ends, each record's length (within the file) and layout (it parses);
* every chunk's CRC of its uncompressed data (a chunk whose CRC is 0 was written without one and is counted
  in :attr:`Scan.chunks_without_crc`), and the records inside it;
* the fields around the CRC-checked data, against what they describe: a chunk's records length and
  uncompressed size against its data, each message index after a chunk (log time and offset of every entry)
  against the messages of its channel in it, and every chunk and metadata index of the summary (offset,
  length, times, sizes, compression, where its message indexes are) against the record it points to;
* the data section CRC (``DataEnd``) and the summary section CRC (``Footer``) when they are not 0.

The cross-checks matter for files without a data section CRC (:mod:`stmot_ros.bags.writer` writes none, nor
does rosbag2's MCAP plugin by default): in a file with chunk CRCs, such as ours, a flipped bit then goes
unnoticed only inside the strings of the Header and Metadata records, which nothing else describes. (rosbag2
Jazzy's plugin leaves the chunk CRCs out as well by default; in its files a change inside a chunk can only be
seen when it breaks the records' layout.)

Every problem is a :class:`Damage` (a :class:`~stmot_ros.bags.errors.BagError`) whose one-line message names
the file and the byte offset of the record that is wrong (for a file cut off mid-write: the offset where it
ends). :func:`scan` reads every record (``stmot info --check``, ``stmot reindex``); :func:`read_summary` only
the footer and the summary section (``stmot info``, opening a bag). The readers read messages with rosbags,
which checks each chunk's CRC as it reads it (twice as fast as the ``mcap`` reader on big image bags), and
turn any failure into the :class:`Damage` that :func:`damage_behind` finds with a scan.
"""
from __future__ import annotations

import io
import struct
import zlib
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import (
    Attachment,
    AttachmentIndex,
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    Message,
    MessageIndex,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)
from mcap.stream_reader import CRCValidationError, get_chunk_data_stream

from stmot_ros.bags.errors import BagError

__all__ = ["Damage", "Scan", "Summary", "damage_behind", "read_header", "read_summary", "scan"]

MAGIC = b"\x89MCAP0\r\n"
_HEAD = 9  # opcode (1 byte) + record length (8 bytes)
_FOOTER_LEN = _HEAD + 20  # summary_start, summary_offset_start (8 bytes each), summary_crc (4)
_RECORDS: dict[int, Any] = {
    Opcode.HEADER: Header, Opcode.FOOTER: Footer, Opcode.SCHEMA: Schema, Opcode.CHANNEL: Channel,
    Opcode.MESSAGE: Message, Opcode.CHUNK: Chunk, Opcode.MESSAGE_INDEX: MessageIndex,
    Opcode.CHUNK_INDEX: ChunkIndex, Opcode.ATTACHMENT: Attachment, Opcode.ATTACHMENT_INDEX: AttachmentIndex,
    Opcode.STATISTICS: Statistics, Opcode.METADATA: Metadata, Opcode.METADATA_INDEX: MetadataIndex,
    Opcode.SUMMARY_OFFSET: SummaryOffset, Opcode.DATA_END: DataEnd,
}
_IN_CHUNK: dict[int, Any] = {Opcode.SCHEMA: Schema, Opcode.CHANNEL: Channel, Opcode.MESSAGE: Message}


class Damage(BagError):
    """An MCAP file is truncated or corrupted at byte ``offset``; the message is one line naming the file."""

    def __init__(self, path: Path, offset: int, reason: str) -> None:
        super().__init__(f"{path}: {reason} at byte offset {offset}")
        self.path, self.offset, self.reason = path, offset, reason


def _name(op: int) -> str:
    try:
        return Opcode(op).name.lower()
    except ValueError:
        return f"opcode 0x{op:02x}"


def _parse(path: Path, pos: int, op: int, body: bytes) -> Any:
    """The record of opcode ``op`` from its ``body`` (None for a user-defined opcode >= 0x80)."""
    cls = _RECORDS.get(op)
    if cls is None:
        if op >= 0x80:
            return None
        raise Damage(path, pos, f"unknown MCAP record opcode 0x{op:02x} (corrupted data)")
    stream = ReadDataStream(io.BytesIO(body))
    try:
        rec = cls.read(stream, len(body)) if op == Opcode.MESSAGE else cls.read(stream)
    except Exception as e:  # noqa: BLE001 - EndOfFile, struct.error, UnicodeDecodeError ... of a bad record
        raise Damage(path, pos, f"malformed {_name(op)} record ({type(e).__name__}: {e})") from None
    if stream.count > len(body):
        raise Damage(path, pos, f"malformed {_name(op)} record (its fields overrun its length)")
    return rec


@dataclass(frozen=True)
class _Unreadable:
    """A message index whose length framing is sound but whose contents do not parse (``damage`` says why)."""

    damage: Damage


def _records(f: IO[bytes], path: Path, size: int, start: int, *, until_footer: bool = True,
             crc: list[int] | None = None, lenient_indexes: bool = False) -> Iterator[tuple[int, int, Any, bytes]]:
    """(offset, opcode, record, raw bytes) of the top-level records from ``start`` up to the Footer (included).
    ``crc`` (a one-element list) accumulates the CRC32 of the bytes before each record's start. With
    ``lenient_indexes`` a message index that does not parse comes as :class:`_Unreadable` (readers rebuild
    indexes; the records after it are still framed) instead of raising."""
    pos = start
    f.seek(pos)
    while True:
        if pos >= size:
            raise Damage(path, pos, "file ends without a footer (truncated, or still being written)")
        head = f.read(_HEAD)
        if len(head) < _HEAD:
            raise Damage(path, pos, "file ends inside a record header (truncated)")
        op, length = struct.unpack("<BQ", head)
        if length > size - pos - _HEAD:
            raise Damage(path, pos, f"{_name(op)} record of {length} bytes runs past the end of the file "
                                    f"({size} bytes): truncated or corrupted")
        body = f.read(length)
        try:
            rec: Any = _parse(path, pos, op, body)
        except Damage as d:
            if not (lenient_indexes and op == Opcode.MESSAGE_INDEX):
                raise
            rec = _Unreadable(d)
        raw = head + body
        yield pos, op, rec, raw
        if crc is not None:
            crc[0] = zlib.crc32(raw, crc[0])
        pos += len(raw)
        if op == Opcode.FOOTER and until_footer:
            return


def _open(path: Path) -> tuple[IO[bytes], int]:
    try:
        f = path.open("rb")
    except OSError as e:
        raise BagError(f"{path}: cannot read: {e.strerror or e}") from None
    size = path.stat().st_size
    if size == 0:
        f.close()
        raise Damage(path, 0, "empty file (0 bytes, no MCAP data)")
    if size < len(MAGIC) or f.read(len(MAGIC)) != MAGIC:
        f.close()
        raise Damage(path, 0, "not an MCAP file (no MCAP magic)" if size >= len(MAGIC)
                     else f"file of {size} bytes ends inside the MCAP magic (truncated)")
    return f, size


@dataclass
class Summary:
    """What a file's summary section says (``statistics`` None when it has none)."""

    statistics: Statistics | None = None
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    chunk_indexes: list[ChunkIndex] = field(default_factory=list)
    metadata_indexes: list[MetadataIndex] = field(default_factory=list)

    def counts(self) -> dict[str, int]:
        """Messages per topic, from the statistics (empty without them)."""
        out: dict[str, int] = {}
        if self.statistics is not None:
            for cid, n in self.statistics.channel_message_counts.items():
                topic = self.channels[cid].topic if cid in self.channels else f"channel {cid}"
                out[topic] = out.get(topic, 0) + int(n)
        return out


def read_header(path: Path | str) -> Header | None:
    """The Header record of the MCAP file ``path`` (None when the first record is not one); Damage when the
    file is empty or not MCAP."""
    path = Path(path)
    f, size = _open(path)
    with f:
        try:
            for _pos, _op, rec, _ in _records(f, path, size, len(MAGIC)):
                return rec if isinstance(rec, Header) else None
        except Damage:
            return None
    return None


def read_summary(path: Path | str) -> Summary | None:
    """The summary section of the MCAP file ``path`` (its CRC checked), or None when the file has a footer
    but no summary. :class:`Damage` when it is empty, truncated (no footer) or the summary is corrupted."""
    path = Path(path)
    f, size = _open(path)
    with f:
        foot_at = size - len(MAGIC) - _FOOTER_LEN
        if foot_at < len(MAGIC):
            raise Damage(path, size, "file ends without a footer (truncated, or still being written)")
        f.seek(size - len(MAGIC))
        if f.read(len(MAGIC)) != MAGIC:
            raise Damage(path, size, "file ends without a footer (truncated, or still being written)")
        f.seek(foot_at)
        head = f.read(_FOOTER_LEN)
        if head[0] != Opcode.FOOTER:
            raise Damage(path, foot_at, "no footer record before the closing magic (corrupted)")
        footer = _parse(path, foot_at, Opcode.FOOTER, head[_HEAD:])
        if footer.summary_start == 0:
            return None
        if not len(MAGIC) <= footer.summary_start <= foot_at:
            raise Damage(path, foot_at, f"footer points to a summary at {footer.summary_start}, outside the file")
        if footer.summary_crc:
            f.seek(footer.summary_start)
            got = zlib.crc32(f.read(foot_at + _HEAD + 16 - footer.summary_start))
            if got != footer.summary_crc:
                raise Damage(path, footer.summary_start, f"summary section CRC mismatch (stored "
                                                         f"{footer.summary_crc:#010x}, computed {got:#010x})")
        summary = Summary()
        for pos, op, rec, _ in _records(f, path, foot_at + _FOOTER_LEN, footer.summary_start):
            if isinstance(rec, Statistics):
                summary.statistics = rec
            elif isinstance(rec, Schema):
                summary.schemas[rec.id] = rec
            elif isinstance(rec, Channel):
                summary.channels[rec.id] = rec
            elif isinstance(rec, ChunkIndex):
                if rec.chunk_start_offset + rec.chunk_length > footer.summary_start:
                    raise Damage(path, pos, f"chunk index points to a chunk at {rec.chunk_start_offset} beyond "
                                            f"the data section")
                summary.chunk_indexes.append(rec)
            elif isinstance(rec, MetadataIndex):
                summary.metadata_indexes.append(rec)
        return summary


@dataclass
class Scan:
    """What :func:`scan` found: records up to the first damage (``damage`` None when the file is whole)."""

    path: Path
    size: int
    damage: Damage | None = None          # the first problem found
    skipped: list[Damage] = field(default_factory=list)  # bad chunks passed over (``keep_going``)
    mended: list[Damage] = field(default_factory=list)   # chunks whose own fields were wrong, records taken
    stopped: Damage | None = None         # what ended the scan before the footer (truncation, bad framing)
    header: Header | None = None
    footer: Footer | None = None
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    counts: dict[int, int] = field(default_factory=dict)  # channel id -> messages in whole chunks
    metadata: list[Metadata] = field(default_factory=list)
    chunks: int = 0
    chunk_offsets: list[int] = field(default_factory=list)  # of the whole chunks
    chunks_without_crc: int = 0
    records: int = 0
    first_ns: int | None = None
    last_ns: int | None = None
    data_end: int = 0  # offset just after the last whole record of the data section before any damage
    skipped_bytes: int = 0  # bytes of the chunks passed over

    @property
    def messages(self) -> int:
        return sum(self.counts.values())

    def topic_counts(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for cid, n in self.counts.items():
            topic = self.channels[cid].topic if cid in self.channels else f"channel {cid}"
            out[topic] = out.get(topic, 0) + n
        return out


OnMessage = Callable[[Schema | None, Channel, Message], None]


def scan(path: Path | str, on_message: OnMessage | None = None, *, keep_going: bool = False) -> Scan:
    """Read every record of the MCAP file ``path`` and check it (see the module doc); stops at the first
    damage and records it in :attr:`Scan.damage` rather than raising (except for a file that cannot be
    opened or has no MCAP magic). With ``keep_going``, a chunk whose CRC or contents are bad is passed over
    (listed in :attr:`Scan.skipped`) when the records around it are intact, and one whose own fields (records
    length, uncompressed size) are wrong around whole records is read and listed in :attr:`Scan.mended`; a
    summary that disagrees with the data is then only recorded in :attr:`Scan.damage`. ``on_message`` receives (schema,
    channel, message) of every message of the whole, CRC-checked chunks (and top-level messages), in file
    order."""
    path = Path(path)
    f, size = _open(path)
    result = Scan(path, size, data_end=len(MAGIC))
    crc = [zlib.crc32(MAGIC)]
    in_summary = False
    in_chunk: dict[int, list[tuple[int, int]]] | None = None  # the last whole chunk: channel -> (log time, offset)
    seen: dict[int, _ChunkSeen] = {}  # the whole chunks by offset
    last: _ChunkSeen | None = None    # the whole chunk the message indexes being read follow
    metadata: dict[int, tuple[int, str]] = {}  # Metadata records: offset -> (length, name)
    with f:
        try:
            for pos, op, rec, raw in _records(f, path, size, len(MAGIC), crc=crc, lenient_indexes=keep_going):
                result.records += 1
                if not isinstance(rec, (MessageIndex, _Unreadable)):
                    last = None
                if isinstance(rec, Chunk):
                    if in_summary:
                        raise Damage(path, pos, "chunk record after the data section ended (corrupted)")
                    try:
                        inner, length = _open_chunk(path, pos, rec)
                    except Damage as d:
                        if not keep_going:
                            raise
                        result.damage = result.damage or d
                        result.skipped.append(d)
                        result.skipped_bytes += len(raw)
                        inner, in_chunk = [], None
                    else:
                        odd = _chunk_header_problem(path, pos, raw, rec, length)
                        if odd is not None:  # the records are whole (their CRC, when written, says so)
                            if not keep_going:
                                raise odd
                            result.damage = result.damage or odd
                            result.mended.append(odd)
                        result.chunks += 1
                        result.chunk_offsets.append(pos)
                        result.chunks_without_crc += rec.uncompressed_crc == 0
                        in_chunk = {}
                        last = seen[pos] = _ChunkSeen(len(raw), rec, sum(isinstance(r, Message) for _, r in inner))
                    for at, r in inner:
                        _take(result, r, on_message, path, pos)
                        if isinstance(r, Message) and in_chunk is not None:
                            in_chunk.setdefault(r.channel_id, []).append((r.log_time, at))
                elif isinstance(rec, (MessageIndex, _Unreadable)):
                    bad = rec.damage if isinstance(rec, _Unreadable) else None
                    if bad is None and in_chunk is not None and sorted(rec.records) != \
                            sorted(in_chunk.get(rec.channel_id, [])):
                        bad = Damage(path, pos, f"message index of channel {rec.channel_id} does not match the "
                                                f"messages of the chunk before it")
                    if bad is not None:
                        if not keep_going:  # an index is only a help to readers, which rebuild it
                            raise bad
                        result.damage = result.damage or bad
                        result.skipped.append(bad)
                        result.skipped_bytes += len(raw)
                    elif last is not None:
                        last.message_indexes[rec.channel_id] = pos
                        last.message_index_length += len(raw)
                elif isinstance(rec, (Schema, Channel, Message)):
                    _take(result, rec, on_message, path, pos)
                elif isinstance(rec, Header):
                    result.header = rec
                elif isinstance(rec, Metadata):
                    result.metadata.append(rec)
                    metadata[pos] = (len(raw), rec.name)
                elif isinstance(rec, DataEnd):
                    if rec.data_section_crc and rec.data_section_crc != crc[0] and not result.skipped:
                        raise Damage(path, pos, f"data section CRC mismatch (stored {rec.data_section_crc:#010x}, "
                                                f"computed {crc[0]:#010x})")
                    in_summary = True
                elif isinstance(rec, Footer):
                    result.footer = rec
                    f.seek(pos + _FOOTER_LEN)
                    if f.read(len(MAGIC)) != MAGIC:
                        raise Damage(path, pos + _FOOTER_LEN, "no closing MCAP magic after the footer")
                    summary = read_summary(path)  # the summary section's CRC and indexes
                    if not (result.skipped or result.mended):  # their indexes describe what is not there
                        bad = _index_problem(path, summary, seen, metadata)
                        if bad is not None and not keep_going:
                            raise bad
                        result.damage = result.damage or bad
                if not in_summary:
                    result.data_end = pos + len(raw)
        except Damage as d:
            result.damage = result.damage or d
            result.stopped = d
    return result


def _open_chunk(path: Path, pos: int, chunk: Chunk) -> tuple[list[tuple[int, Any]], int]:
    """(offset in the uncompressed data, record) of the records inside ``chunk`` (at ``pos``), and the length
    of that data; its CRC checked
    (``mcap``'s :func:`~mcap.stream_reader.get_chunk_data_stream` decompresses and checks it; the records are
    read as its ``breakup_chunk`` reads them, fields added at a record's end by a newer writer skipped); Damage
    when the chunk's records cannot be had."""
    try:
        stream, length = get_chunk_data_stream(chunk, validate_crc=True)
    except CRCValidationError as e:
        raise Damage(path, pos, f"chunk CRC mismatch (stored {e.expected:#010x}, computed {e.actual:#010x})") \
            from None
    except Exception as e:  # noqa: BLE001 - corrupted compressed data, unknown compression
        raise Damage(path, pos, f"chunk data cannot be read ({type(e).__name__}: {e})") from None
    records: list[tuple[int, Any]] = []
    try:
        while stream.count < length:
            at = stream.count
            op, size = stream.read1(), stream.read8()
            end = at + _HEAD + size
            cls = _IN_CHUNK.get(op)
            if cls is not None:
                records.append((at, cls.read(stream, size) if op == Opcode.MESSAGE else cls.read(stream)))
            if stream.count > end:
                raise ValueError(f"{_name(op)} record at {at} overruns its length")
            stream.read(end - stream.count)
    except Exception as e:  # noqa: BLE001 - the records inside are malformed
        raise Damage(path, pos, f"malformed records inside the chunk ({type(e).__name__}: {e})") from None
    return records, length


def _chunk_header_problem(path: Path, pos: int, raw: bytes, chunk: Chunk, data_length: int) -> Damage | None:
    """What in the chunk record's own fields (outside its CRC) disagrees with its contents: the records length
    (a length past the record's end reads as the same, shorter data) and the uncompressed size. Its time range
    is compared with the chunk's index in the summary instead (:func:`_index_problem`): old writers stored the
    first and the last message's times there, which need not hold every message."""
    declared = struct.unpack_from("<Q", raw, _HEAD + 32 + len(chunk.compression.encode()))[0]
    if declared != len(chunk.data):
        return Damage(path, pos, f"chunk's records length says {declared} bytes, the record holds {len(chunk.data)}")
    if data_length != chunk.uncompressed_size:
        return Damage(path, pos, f"chunk says {chunk.uncompressed_size} uncompressed bytes but holds {data_length}")
    return None


@dataclass
class _ChunkSeen:
    """A whole chunk as the scan found it: what its index in the summary must say."""

    length: int
    chunk: Chunk
    messages: int
    message_indexes: dict[int, int] = field(default_factory=dict)  # channel id -> offset of its index record
    message_index_length: int = 0


def _index_problem(path: Path, summary: Summary | None, seen: dict[int, _ChunkSeen],
                   metadata: dict[int, tuple[int, str]]) -> Damage | None:
    """Where a chunk or metadata index of the summary (CRC-checked) disagrees with the record it points to
    (``seen``: the whole chunks by offset; ``metadata``: offset -> (length, name) of the Metadata records); None
    when they agree. The times of a chunk without messages are not compared (writers put different
    placeholders in the chunk and in its index)."""
    if summary is None:
        return None
    for mx in summary.metadata_indexes:
        if metadata.get(mx.offset) != (mx.length, mx.name):
            return Damage(path, mx.offset, f"the summary indexes metadata {mx.name!r} of {mx.length} bytes here, "
                                           f"but the record here is {metadata.get(mx.offset, 'none')}")
    for ix in summary.chunk_indexes:
        got = seen.get(ix.chunk_start_offset)
        if got is None:
            return Damage(path, ix.chunk_start_offset, "the summary indexes a chunk here, but no whole chunk starts "
                                                       "at this offset")
        c = got.chunk
        found = {"chunk_length": got.length, "compression": c.compression, "compressed_size": len(c.data),
                 "uncompressed_size": c.uncompressed_size}
        if got.messages:
            found |= {"message_start_time": c.message_start_time, "message_end_time": c.message_end_time}
        if ix.message_index_offsets:
            found |= {"message_index_offsets": got.message_indexes, "message_index_length": got.message_index_length}
        for name, value in found.items():
            if getattr(ix, name) != value:
                return Damage(path, ix.chunk_start_offset, f"chunk does not match its index in the summary ({name}:"
                                                           f" {value} in the chunk, {getattr(ix, name)} in the index)")
    return None


def _take(result: Scan, rec: Any, on_message: OnMessage | None, path: Path, pos: int) -> None:
    if isinstance(rec, Schema):
        result.schemas.setdefault(rec.id, rec)
    elif isinstance(rec, Channel):
        result.channels.setdefault(rec.id, rec)
    elif isinstance(rec, Message):
        channel = result.channels.get(rec.channel_id)
        if channel is None:
            raise Damage(path, pos, f"message on channel {rec.channel_id}, which no channel record defines")
        result.counts[rec.channel_id] = result.counts.get(rec.channel_id, 0) + 1
        result.first_ns = rec.log_time if result.first_ns is None else min(result.first_ns, rec.log_time)
        result.last_ns = rec.log_time if result.last_ns is None else max(result.last_ns, rec.log_time)
        if on_message is not None:
            on_message(result.schemas.get(channel.schema_id), channel, rec)


def damage_behind(files: Sequence[Path], exc: BaseException) -> BagError:
    """The error to raise for ``exc``, which reading the MCAP ``files`` raised (rosbags' "Chunk checksum
    mismatch", a struct error, a MemoryError of a corrupted length ...): the first :class:`Damage` that
    :func:`scan` finds in them, naming the file and offset; else a BagError with the text of ``exc``."""
    for file in files:
        try:
            found = scan(file).damage
        except BagError as e:  # empty, not MCAP, unreadable
            return e
        if found is not None:
            return found
    where = files[0] if len(files) == 1 else ", ".join(str(f) for f in files)
    return BagError(f"{where}: cannot read messages: {type(exc).__name__}: {exc}")
