"""reindex: a bag cut off mid-write (the hidden folder a killed writer leaves, a truncated copy) or damaged becomes
a valid, CRC-checked bag again holding every whole chunk, marked incomplete; ``stmot reindex`` says what it
recovered. (The real kill -9 of a recording process is in test/replay/test_recorder.py.)"""
from __future__ import annotations

import shutil
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader
from rosbags.rosbag2 import Reader

from msg_adapters.typestore import typestore
from stmot_ros.bags import BagError, BagWriter, bag_info, convert_sequence
from stmot_ros.bags.integrity import read_summary, scan
from stmot_ros.bags.reindex import reindex
from stmot_ros.cli import main

from .conftest import SeqFactory
from .formats import flip_bytes, truncate

STRING = "std_msgs/msg/String"


def killed_writer(root: Path, name: str, written: int, flush_messages: int) -> tuple[Path, int]:
    """The hidden folder a writer leaves when killed after ``written`` messages (a copy taken while it is
    open, as the kill would find it), and how many of them had been flushed."""
    store = typestore()
    w = BagWriter(root / name, store=store, flush_messages=flush_messages)
    w.open()
    w.set_custom_data({"stmot.log_time": "receive"})
    t = w.add_topic("/chatter", STRING, [])
    for i in range(written):
        w.write_message(t, 1_000 + i, store.types[STRING](data=f"hello {i}"))
    hidden = w.partial_folder.parent
    copy = root / hidden.name.replace(".partial-", ".partial-copy")
    shutil.copytree(hidden, copy)
    w.abort()
    return copy, written // flush_messages * flush_messages


def read_strings(bag: Path) -> list[str]:
    store = typestore()
    with Reader(bag) as r:
        return [store.deserialize_cdr(raw, c.msgtype).data for c, _, raw in r.messages()]


def test_the_hidden_folder_of_a_killed_writer_is_recovered(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    hidden, flushed = killed_writer(tmp_path, "rec", 47, 10)
    meta = yaml.safe_load((hidden / "rec" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["message_count"] == flushed == 40 and meta["custom_data"]["stmot.complete"] == "false"
    with pytest.raises(BagError, match="without a footer"):
        bag_info(hidden / "rec")
    assert main(["reindex", str(hidden)]) == 0
    out = capsys.readouterr().out
    assert f"recovered 40 messages into {tmp_path / 'rec'}" in out and "/chatter: 40" in out
    assert "marked incomplete" in out
    bag = tmp_path / "rec"
    assert not hidden.exists() and read_strings(bag) == [f"hello {i}" for i in range(40)]
    info = bag_info(bag)
    assert info.message_count == 40 and info.custom_data["stmot.complete"] == "false"
    assert "stmot reindex" in info.custom_data["stmot.incomplete_reason"]
    assert info.custom_data["stmot.log_time"] == "receive"  # the recording's own custom_data is kept
    found = scan(bag / "rec.mcap")
    assert found.damage is None and found.chunks_without_crc == 0
    with (bag / "rec.mcap").open("rb") as f:  # an independent reader, CRCs validated
        assert len(list(make_reader(f, validate_crcs=True).iter_messages())) == 40


def test_a_truncated_bag_is_reindexed_in_place(make_seq: SeqFactory, tmp_path: Path) -> None:
    bag = convert_sequence(make_seq(frames=6), tmp_path / "out").bag
    file = bag / "SEQ-01.mcap"
    size = file.stat().st_size
    truncate(file, 0.5)
    res = reindex(bag)
    assert res.bag == bag and res.damage is not None and res.size_bytes == size // 2
    assert not res.complete and res.messages < 31
    summary = read_summary(file)
    assert summary is not None and sum(summary.counts().values()) == res.messages
    assert bag_info(bag).message_count == res.messages


def test_reindex_into_another_folder_and_of_a_whole_bag(make_seq: SeqFactory, tmp_path: Path) -> None:
    bag = convert_sequence(make_seq(frames=6), tmp_path / "out").bag
    before = (bag / "SEQ-01.mcap").read_bytes()
    (bag / "metadata.yaml").unlink()  # lost metadata: rebuilt from the file
    res = reindex(bag / "SEQ-01.mcap", tmp_path / "copy")
    assert (bag / "SEQ-01.mcap").read_bytes() == before  # the source is untouched
    assert res.damage is None and res.complete and res.messages == 31 and res.dropped_bytes == 0
    info = bag_info(tmp_path / "copy")
    assert info.message_count == 31 and {t.name: t.count for t in info.topics}["/tf_static"] == 1
    assert "stmot.complete" not in info.custom_data  # a whole file is not marked
    meta = yaml.safe_load((tmp_path / "copy" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    tf = next(t for t in meta["topics_with_message_count"] if t["topic_metadata"]["name"] == "/tf_static")
    assert tf["topic_metadata"]["offered_qos_profiles"][0]["durability"] == "transient_local"
    assert tf["topic_metadata"]["type_description_hash"].startswith("RIHS01_")


def test_a_damaged_chunk_is_skipped(tmp_path: Path) -> None:
    hidden, _ = killed_writer(tmp_path, "rec", 40, 10)
    file = hidden / "rec" / "rec.mcap"
    whole = scan(file)
    assert whole.messages == 40 and len(whole.chunk_offsets) == 4
    flip_bytes(file, whole.chunk_offsets[1] + 100, 8)  # inside the second chunk's messages
    res = reindex(hidden, tmp_path / "out")
    assert res.skipped_chunks == 1 and res.messages == 30 and not res.complete


def test_reindex_errors(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    assert main(["reindex", str(tmp_path / "nope")]) == 2
    assert "not found" in capsys.readouterr().err
    empty = tmp_path / "e"
    empty.mkdir()
    assert main(["reindex", str(empty)]) == 2
    assert "no .mcap file" in capsys.readouterr().err
    hidden, _ = killed_writer(tmp_path, "rec", 5, 2)
    (tmp_path / "rec").mkdir()
    assert main(["reindex", str(hidden)]) == 2
    err = capsys.readouterr().err
    assert "exists; give -o OUT" in err and len(err.strip().splitlines()) == 1
    zero = tmp_path / "z"
    zero.mkdir()
    (zero / "z.mcap").write_bytes(b"")
    assert main(["reindex", str(zero)]) == 2
    assert "empty file" in capsys.readouterr().err


def test_a_damaged_message_index_loses_no_message(tmp_path: Path) -> None:
    """An index is only a help to readers: one that does not match its chunk is skipped, every message of the
    chunks after it is kept, and the damaged source is not deleted."""
    import struct

    hidden, _ = killed_writer(tmp_path, "rec", 40, 10)
    file = hidden / "rec" / "rec.mcap"
    first = scan(file).chunk_offsets[0]
    with file.open("rb") as f:
        f.seek(first + 1)
        (length,) = struct.unpack("<Q", f.read(8))
    index = first + 9 + length                   # the message index record after the first chunk
    flip_bytes(file, index + 9 + 2 + 4 + 1, 1)   # inside its first log time
    res = reindex(hidden, tmp_path / "out")
    assert res.messages == 40 and res.skipped_chunks == 1 and not res.complete
    assert read_strings(tmp_path / "out") == [f"hello {i}" for i in range(40)]
    assert res.original is None and hidden.exists()  # reindexed elsewhere with -o: the source stays anyway
    assert scan(file).damage is not None and "message index" in scan(file).damage.reason
