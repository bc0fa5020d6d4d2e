"""integrity: every damaged MCAP file (flipped bytes, cut off, empty, corrupted summary) is one Damage naming the
file and the byte offset; whole files pass, with every chunk CRC checked."""
from __future__ import annotations

import struct
from pathlib import Path

import pytest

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
