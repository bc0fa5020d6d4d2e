"""integrity: every damaged MCAP file (flipped bytes, cut off, empty, corrupted summary) is one Damage naming the
file and the byte offset; whole files pass, with every chunk CRC checked."""
from __future__ import annotations

import struct
from pathlib import Path

import pytest
from mcap.opcode import Opcode
from mcap.writer import CompressionType, IndexType, Writer

from msg_adapters.typestore import typestore
from stmot_ros.bags import BagWriter, convert_sequence
from stmot_ros.bags import BagReader
from stmot_ros.bags.integrity import Damage, damage_behind, read_header, read_summary, scan

from .conftest import SeqFactory
from .formats import corrupt_summary_length, flip_bytes, truncate

STRING = "std_msgs/msg/String"


def chatter_bag(path: Path, count: int, flush_messages: int | None = None) -> Path:
    """A bag of ``count`` /chatter strings; with ``flush_messages`` a chunk per that many messages."""
    store = typestore()
    with BagWriter(path, store=store, flush_messages=flush_messages) as w:
        t = w.add_topic("/chatter", STRING, [])
        for i in range(count):
            w.write_message(t, 1_000 + i, store.types[STRING](data=f"hello {i} " + "x" * 200))
    return path / f"{path.name}.mcap"


def chunk_offsets(file: Path) -> list[int]:
    summary = read_summary(file)
    assert summary is not None
    return [c.chunk_start_offset for c in summary.chunk_indexes]


def test_a_whole_converted_bag_passes(make_seq: SeqFactory, tmp_path: Path) -> None:
    bag = convert_sequence(make_seq(frames=6), tmp_path / "out").bag
    file = bag / "SEQ-01.mcap"
    found = scan(file)
    assert found.damage is None and found.footer is not None
    assert found.chunks >= 1 and found.chunks_without_crc == 0  # every chunk carries its CRC
    assert found.messages == 31 and found.topic_counts()["/detections"] == 6
    summary = read_summary(file)
    assert summary is not None and summary.counts() == found.topic_counts()
    assert read_header(file).profile == "ros2"
    with BagReader(bag) as r:
        assert len(list(r.messages("/detections"))) == 6
    assert str(damage_behind([file], ValueError("x"))) == f"{file}: cannot read messages: ValueError: x"


def test_flipped_bytes_are_a_crc_mismatch_at_the_chunk(tmp_path: Path) -> None:
    file = chatter_bag(tmp_path / "b", 40, flush_messages=10)
    chunks = chunk_offsets(file)
    assert len(chunks) == 4
    flip_bytes(file, chunks[2] + 200)  # inside the third chunk's messages
    found = scan(file)
    assert found.damage is not None and found.damage.offset == chunks[2]
    assert "chunk CRC mismatch" in str(found.damage) and str(file) in str(found.damage)
    assert found.messages == 20  # the two chunks before it
    with BagReader(file.parent) as r:  # rosbags notices the CRC, the scan says where
        with pytest.raises(Damage, match=rf"chunk CRC mismatch .* at byte offset {chunks[2]}$"):
            list(r.messages("/chatter"))
    again = scan(file, keep_going=True)  # the records around it are intact: the fourth chunk is read
    assert len(again.skipped) == 1 and again.messages == 30 and again.footer is not None


def test_truncated_empty_and_foreign_files(tmp_path: Path) -> None:
    file = chatter_bag(tmp_path / "b", 40, flush_messages=10)
    size = truncate(file, 0.5)
    with pytest.raises(Damage, match=rf"{file}: file ends without a footer .* at byte offset {size}$"):
        read_summary(file)
    found = scan(file)
    assert found.damage is not None and found.footer is None
    assert found.messages in (10, 20) and found.data_end <= size
    with pytest.raises(Damage, match="without a footer"):
        BagReader(file.parent).__enter__()
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    with pytest.raises(Damage, match=r"empty file \(0 bytes, no MCAP data\) at byte offset 0"):
        read_summary(empty)
    with pytest.raises(Damage, match="empty file"):
        scan(empty)
    short = tmp_path / "short.mcap"
    short.write_bytes(b"\x89MCA")
    with pytest.raises(Damage, match="ends inside the MCAP magic"):
        read_summary(short)
    text = tmp_path / "text.mcap"
    text.write_text("this is not an MCAP file at all\n")
    with pytest.raises(Damage, match="no MCAP magic"):
        read_summary(text)


def test_a_corrupted_summary_is_found_by_its_crc_or_its_length(tmp_path: Path) -> None:
    file = chatter_bag(tmp_path / "b", 12)
    at = corrupt_summary_length(file)
    with pytest.raises(Damage, match=rf"summary section CRC mismatch .* at byte offset {at}$"):
        read_summary(file)
    data = bytearray(file.read_bytes())
    struct.pack_into("<I", data, len(data) - 8 - 4, 0)  # no summary CRC: the length itself is checked
    file.write_bytes(bytes(data))
    with pytest.raises(Damage, match=rf"runs past the end of the file .* at byte offset {at}$"):
        read_summary(file)
    with pytest.raises(Damage, match="runs past the end"):
        BagReader(file.parent).__enter__()
    assert scan(file).messages == 12  # the data section is whole


def test_flipped_bytes_anywhere_are_found(tmp_path: Path) -> None:
    file = chatter_bag(tmp_path / "b", 40, flush_messages=10)
    original = file.read_bytes()
    for at in range(8, len(original) - 64, len(original) // 23):
        file.write_bytes(original)
        flip_bytes(file, at, 16)
        found = scan(file)
        assert found.damage is not None, f"16 bytes flipped at {at} went unnoticed"
        assert found.damage.offset <= at + 16


def _records_at(data: bytes) -> list[tuple[int, int, int]]:
    """(offset, opcode, whole length) of the top-level records of an MCAP file, by hand (the test's oracle)."""
    out, pos = [], 8
    while pos < len(data) - 8:
        op, length = struct.unpack_from("<BQ", data, pos)
        out.append((pos, op, 9 + length))
        pos += 9 + length
    return out


def test_without_a_data_section_crc_a_flipped_bit_is_missed_only_in_the_header_and_metadata_strings(
        tmp_path: Path) -> None:
    """Every single-bit flip of a small bag (no data-section CRC, as rosbag2 writes): found, except inside the
    Header and Metadata records, whose strings nothing else describes."""
    file = chatter_bag(tmp_path / "b", 20, flush_messages=5)
    original = file.read_bytes()
    records = _records_at(original)
    data_end = next(r for r in records if r[1] == Opcode.DATA_END)
    assert struct.unpack_from("<I", original, data_end[0] + 9)[0] == 0  # no data-section CRC
    missed: set[int] = set()
    for at in range(len(original)):
        flipped = bytearray(original)
        flipped[at] ^= 1 << (at % 8)
        file.write_bytes(bytes(flipped))
        try:
            found = scan(file).damage
        except Damage:  # the magic
            continue
        if found is None:
            missed.add(next(op for pos, op, n in records if pos <= at < pos + n))
    assert missed <= {Opcode.HEADER, Opcode.METADATA}


def test_a_message_index_with_a_wrong_offset_is_found(tmp_path: Path) -> None:
    file = chatter_bag(tmp_path / "b", 20, flush_messages=5)
    data = bytearray(file.read_bytes())
    pos = next(p for p, op, _ in _records_at(bytes(data)) if op == Opcode.MESSAGE_INDEX)
    # channel id (2), entries length (4), then (log time, offset) pairs: move the second entry's offset by one
    struct.pack_into("<Q", data, pos + 9 + 6 + 16 + 8, struct.unpack_from("<Q", data, pos + 9 + 6 + 16 + 8)[0] + 1)
    file.write_bytes(bytes(data))
    found = scan(file)
    assert found.damage is not None and found.damage.offset == pos
    assert "message index of channel" in found.damage.reason


def test_a_chunk_that_disagrees_with_its_index_in_the_summary_is_found(tmp_path: Path) -> None:
    """A summary without a CRC (some writers leave it 0) whose chunk index says another end time."""
    file = chatter_bag(tmp_path / "b", 20, flush_messages=5)
    data = bytearray(file.read_bytes())
    summary = read_summary(file)
    assert summary is not None
    second = summary.chunk_indexes[1]
    pos = next(p for p, op, _ in _records_at(bytes(data))
               if op == Opcode.CHUNK_INDEX and struct.unpack_from("<Q", data, p + 9 + 16)[0] == second.chunk_start_offset)
    struct.pack_into("<Q", data, pos + 9 + 8, second.message_end_time + 7)  # message_end_time
    struct.pack_into("<I", data, len(data) - 8 - 4, 0)  # the footer's summary CRC: none
    file.write_bytes(bytes(data))
    found = scan(file)
    assert found.damage is not None and found.damage.offset == second.chunk_start_offset
    assert "chunk does not match its index in the summary (message_end_time" in found.damage.reason


@pytest.mark.parametrize("compression", [CompressionType.ZSTD, CompressionType.LZ4, CompressionType.NONE])
@pytest.mark.parametrize("indexes", [IndexType.ALL, IndexType.NONE])
def test_other_writers_files_pass(tmp_path: Path, compression: CompressionType, indexes: IndexType) -> None:
    """Compressed chunks, no message or chunk indexes, a data-section CRC: all whole."""
    file = tmp_path / "x.mcap"
    with file.open("wb") as f:
        w = Writer(f, chunk_size=2_000, compression=compression, index_types=indexes, enable_data_crcs=True)
        w.start(profile="ros2", library="another writer")
        ch = w.register_channel("/chatter", "cdr", w.register_schema(STRING, "ros2msg", b"string data"))
        for i in range(50):
            w.add_message(ch, 1_000 + 3 * (i % 7) + i, b"m" * (10 + i), 1_000 + i)
        w.add_metadata("rosbag2", {"ROS_DISTRO": "jazzy"})
        w.finish()
    found = scan(file)
    assert found.damage is None and found.messages == 50 and found.chunks > 1
    original = file.read_bytes()
    header = _records_at(original)[0]
    flipped = bytearray(original)
    flipped[header[0] + header[2] - 2] ^= 1  # in the Header's library string: only the data-section CRC sees it
    file.write_bytes(bytes(flipped))
    found = scan(file)
    assert found.damage is not None and "data section CRC mismatch" in found.damage.reason


@pytest.mark.parametrize("field, at, change", [("records length", 32 + 7, 0x01), ("uncompressed size", 16, 0x40)])
def test_a_chunk_whose_own_length_field_is_wrong_is_damage_but_reindex_keeps_its_records(
        tmp_path: Path, field: str, at: int, change: int) -> None:
    """Fields outside the chunk CRC: the strict scan stops there; with keep_going the records (which the CRC
    vouches for) are taken and the chunk listed as mended."""
    file = chatter_bag(tmp_path / "b", 40, flush_messages=10)
    chunk = chunk_offsets(file)[1]
    data = bytearray(file.read_bytes())
    data[chunk + 9 + at] ^= change
    file.write_bytes(bytes(data))
    found = scan(file)
    assert found.damage is not None and found.damage.offset == chunk and found.messages == 10
    again = scan(file, keep_going=True)
    assert again.messages == 40 and not again.skipped and len(again.mended) == 1
    assert again.mended[0].offset == chunk and again.damage is again.mended[0]


def test_fields_a_newer_writer_adds_at_a_records_end_are_skipped() -> None:
    """The MCAP spec lets records grow at the end; readers ignore what they do not know."""
    from mcap.data_stream import RecordBuilder
    from mcap.records import Chunk, Schema

    from stmot_ros.bags.integrity import _open_chunk

    b = RecordBuilder()
    Schema(id=1, name="s", encoding="ros2msg", data=b"string data").write(b)
    one = bytearray(b.end())
    struct.pack_into("<Q", one, 1, struct.unpack_from("<Q", one, 1)[0] + 4)
    records = (bytes(one) + b"\x00\x01\x02\x03") * 2  # two schema records, each with 4 bytes more
    chunk = Chunk(compression="", data=records, message_start_time=0, message_end_time=0, uncompressed_crc=0,
                  uncompressed_size=len(records))
    got, length = _open_chunk(Path("x.mcap"), 0, chunk)
    assert length == len(records) and [(at, r.name) for at, r in got] == [(0, "s"), (len(one) + 4, "s")]
