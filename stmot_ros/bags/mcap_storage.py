"""rosbags' MCAP storage writer with rosbag2 Jazzy's channel metadata and copy-free chunks (used by
:class:`~stmot_ros.bags.writer.BagWriter`).

Two changes to ``rosbags.rosbag2.storage_mcap.McapWriter`` (its header, schema/channel records, summary and
footer are kept): channels carry the ``offered_qos_profiles`` *and* ``topic_type_hash`` metadata that rosbag2
Jazzy's MCAP plugin writes (so a bare ``.mcap`` still tells its type hashes), and message bytes are not copied
after serialization: a chunk is kept as a list of buffers and written with ``writev``, and :class:`FileSlice`
parts (the image files of a passthrough conversion) are copied into the bag by the kernel with ``sendfile``,
as a plain file copy is. The chunk records are byte-identical to rosbags' own (``test/bags/test_writer.py``).
This uses rosbags internals (``PendingChunk``, ``Channel``, ``write_*``): pin rosbags to 0.11.x.
"""
from __future__ import annotations

import errno
import importlib.metadata
import os
import struct
from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from io import BytesIO
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.interfaces import Connection
from rosbags.rosbag2.storage_mcap import (
    Channel,
    McapWriter,
    PendingChunk,
    write_channel,
    write_string,
    write_uint16,
    write_uint32,
    write_uint64,
)

from stmot_ros.bags.errors import BagError


@dataclass(frozen=True)
class FileSlice:
    """``length`` bytes at ``offset`` of the open file descriptor ``fd``, as a part of a message: the kernel
    copies them into the bag (``os.sendfile``, as a plain file copy does), so they never pass through Python.
    The storage closes ``fd`` once they are written, or when the bag is aborted. ``name`` is for errors."""

    fd: int
    offset: int
    length: int
    name: str = ""


Part = bytes | bytearray | memoryview | FileSlice
Buffers = Part | Sequence[Part]


def _nbytes(part: Part) -> int:
    return part.length if isinstance(part, FileSlice) else memoryview(part).nbytes


_MESSAGE_HEAD = struct.Struct("<BQHIQQ")  # opcode, record length, channel id, sequence, log time, publish time
_HEAD_SIZE = _MESSAGE_HEAD.size
_CHUNK_HEAD = struct.Struct("<BQQQQI")    # opcode, record length, start, end, uncompressed size, uncompressed crc
_CHUNK_LIMIT = 2**20                       # close a chunk past 1 MiB, as rosbags does
_SMALL = 1 << 16                           # buffers below this are copied, larger ones referenced
_INDEX_HEAD = struct.Struct("<BQHI")       # opcode, record length, channel id, index length


class _Pieces:
    """A write-only stand-in for the chunk's BytesIO: keeps references to large buffers instead of copying."""

    __slots__ = ("parts", "size")

    def __init__(self) -> None:
        self.parts: list[bytes | memoryview | FileSlice] = []
        self.size = 0

    def write(self, data: Part) -> int:
        """Append ``data``: bytes and FileSlices as they are, other buffers copied when small."""
        if type(data) is bytes or isinstance(data, FileSlice):
            self.parts.append(data)
            n = _nbytes(data)
        else:
            n = memoryview(data).nbytes
            self.parts.append(bytes(data) if n < _SMALL else memoryview(data).cast("B"))
        self.size += n
        return n

    def release(self) -> None:
        """Close the file descriptors of slices not written yet."""
        for part in self.parts:
            if isinstance(part, FileSlice):
                _close_quietly(part.fd)
        self.parts = []

    def tell(self) -> int:
        return self.size


class _McapStorage(McapWriter):
    """rosbags' MCAP storage writer with rosbag2 Jazzy's channel metadata and copy-free chunks.

    (A background thread for the chunk output was tried and was slower: after each ``sendfile`` it waits up
    to the interpreter's 5 ms switch interval for the GIL.)"""

    def __init__(self, path: Path, compression: Any) -> None:
        # McapWriter.__init__ less its importlib.metadata lookup per bag (~1 ms); BagWriter never compresses.
        self.path = path / f"{path.name}.mcap"
        self.bio = self.path.open("xb")
        self.bio.write(b"\x89MCAP\x30\r\n")
        rec = BytesIO()
        write_string(rec, "ros2")
        write_string(rec, f"rosbags-{_rosbags_version()}")
        self.bio.write(b"\x01" + struct.pack("<Q", rec.tell()) + rec.getvalue())
        self.schemas = []
        self.channels = []
        self.chunks = []
        self.chunk = PendingChunk(2**63 - 1, 0, _Pieces(), defaultdict(list))  # type: ignore[arg-type]
        self.compression = ""
        self.compressor = lambda x: x
        self.message_start_time = 2**63 - 1
        self.message_end_time = 0
        self.channel_stats = {}

    def add_connection(self, connection: Connection, offered_qos_profiles: str) -> None:
        meta = BytesIO()
        write_string(meta, "offered_qos_profiles")
        write_string(meta, offered_qos_profiles)
        write_string(meta, "topic_type_hash")
        write_string(meta, connection.digest)
        self.channels.append(Channel(connection.id, connection.msgtype, connection.topic,
                                     connection.ext.serialization_format, meta.getvalue()))  # type: ignore[union-attr]
        self.channel_stats[connection.id] = 0
        write_channel(self.chunk.bio, self.channels[-1], self.schemas)

    def write(self, connection: Connection, timestamp: int, data: Buffers) -> None:  # type: ignore[override]
        self.write_many(timestamp, ((connection, data),))

    def write_many(self, timestamp: int, items: Sequence[tuple[Connection, Buffers]]) -> int:
        """Append messages that share ``timestamp``; returns their payload bytes."""
        chunk = self.chunk
        pieces: _Pieces = chunk.bio  # type: ignore[assignment]
        parts, pos, total = pieces.parts, pieces.size, 0
        msgs, stats, head = chunk.msgs, self.channel_stats, _MESSAGE_HEAD.pack
        for conn, data in items:
            if type(data) is bytes:  # the common case: one immutable buffer, kept as it is
                size = len(data)
                msgs[conn.id].append((timestamp, pos))
                parts.append(head(0x05, 22 + size, conn.id, 0, timestamp, timestamp))
                parts.append(data)
            else:
                seq = (data,) if isinstance(data, (bytearray, memoryview, FileSlice)) else data
                size = sum(map(_nbytes, seq))
                msgs[conn.id].append((timestamp, pos))
                parts.append(head(0x05, 22 + size, conn.id, 0, timestamp, timestamp))
                pieces.size = pos + _HEAD_SIZE
                for part in seq:
                    pieces.write(part)
            pos += _HEAD_SIZE + size
            total += size
            stats[conn.id] += 1
        pieces.size = pos
        self.message_start_time = min(timestamp, self.message_start_time)
        self.message_end_time = max(timestamp, self.message_end_time)
        chunk.message_start_time = min(timestamp, chunk.message_start_time)
        chunk.message_end_time = max(timestamp, chunk.message_end_time)
        if pos > _CHUNK_LIMIT:
            self.close_chunk()
        return total

    def close_chunk(self) -> None:
        """Write the pending chunk and its message indexes straight to the file descriptor: runs of buffers
        with one ``writev``, file slices with ``sendfile`` (kernel-side copies)."""
        chunk = self.chunk
        pieces: _Pieces = chunk.bio  # type: ignore[assignment]
        size = pieces.size
        out = self.bio
        out.flush()
        fd = out.fileno()
        chunk_start = out.tell()
        chunk_end = chunk_start + _CHUNK_HEAD.size + 12 + size
        group: list[bytes | memoryview] = [
            _CHUNK_HEAD.pack(0x06, 8 + 8 + 8 + 4 + 4 + 8 + size, chunk.message_start_time,
                             chunk.message_end_time, size, 0),
            struct.pack("<IQ", 0, size)]  # compression "" and the records' length
        parts, pieces.parts = pieces.parts, []
        pos = chunk_end
        offsets = []
        try:
            for k, part in enumerate(parts):
                if isinstance(part, FileSlice):
                    _writev(fd, group)
                    group = []
                    parts[k] = b""
                    _send(fd, part)
                else:
                    group.append(part)
            for cid, msgs in chunk.msgs.items():
                offsets.append((cid, pos))
                index = np.array(msgs, dtype="<u8").tobytes()
                group.append(_INDEX_HEAD.pack(0x07, 6 + len(index), cid, len(index)))
                group.append(index)
                pos += _INDEX_HEAD.size + len(index)
            _writev(fd, group)
        except BaseException:
            pieces.parts = [x for x in parts if isinstance(x, FileSlice)]  # closed by abort()
            raise
        finally:
            out.seek(0, os.SEEK_END)
        if out.tell() != pos:
            raise BagError(f"{self.path}: chunk ends at byte {out.tell()}, expected {pos}")
        rec = BytesIO()
        write_uint64(rec, chunk.message_start_time)
        write_uint64(rec, chunk.message_end_time)
        write_uint64(rec, chunk_start)
        write_uint64(rec, chunk_end - chunk_start)
        write_uint32(rec, len(offsets) * 10)
        for cid, offset in offsets:
            write_uint16(rec, cid)
            write_uint64(rec, offset)
        write_uint64(rec, pos - chunk_end)
        write_string(rec, "")
        write_uint64(rec, size)
        write_uint64(rec, size)
        self.chunks.append(rec)
        self.chunk = PendingChunk(2**63 - 1, 0, _Pieces(), defaultdict(list))  # type: ignore[arg-type]

    def abort(self) -> None:
        self.chunk.bio.release()  # type: ignore[attr-defined]
        super().abort()


_IOV_MAX = 512


@lru_cache(maxsize=1)
def _rosbags_version() -> str:
    return importlib.metadata.version("rosbags")


def _writev(fd: int, buffers: list[bytes | memoryview]) -> None:
    """Write every buffer at the descriptor's offset, in order (``writev``, continuing after short writes)."""
    while buffers:
        batch = buffers[:_IOV_MAX]
        want = sum(map(len, batch))  # bytes, or byte-format memoryviews (_Pieces casts them)
        done = os.writev(fd, batch)
        if done == want:
            buffers = buffers[_IOV_MAX:]
            continue
        if done <= 0:
            raise OSError(errno.EIO, "writev wrote nothing")
        rest: list[bytes | memoryview] = []
        for b in batch:  # drop what was written, keep the rest
            n = memoryview(b).nbytes
            if done >= n:
                done -= n
            else:
                rest.append(memoryview(b).cast("B")[done:])
                done = 0
        buffers = rest + buffers[_IOV_MAX:]


def _send(fd: int, part: FileSlice) -> None:
    """Append ``part`` at the descriptor's offset with ``sendfile`` (pread + write where unsupported); closes
    the slice's descriptor."""
    try:
        done = 0
        try:
            while done < part.length:
                sent = os.sendfile(fd, part.fd, part.offset + done, part.length - done)
                if sent == 0:
                    break
                done += sent
        except OSError as e:
            if done or e.errno not in (errno.EINVAL, errno.ENOSYS, errno.EOPNOTSUPP):
                raise
            while done < part.length:
                data = os.pread(part.fd, min(part.length - done, 1 << 20), part.offset + done)
                if not data:
                    break
                _writev(fd, [data])
                done += len(data)
        if done != part.length:
            raise BagError(f"{part.name or 'fd %d' % part.fd}: file shrank while being written into the bag "
                           f"({done} of {part.length} bytes)")
    finally:
        os.close(part.fd)


def _close_quietly(fd: int) -> None:
    try:
        os.close(fd)
    except OSError:
        pass
