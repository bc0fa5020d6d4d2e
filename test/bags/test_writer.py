"""BagWriter: atomic publication, rosbag2 Jazzy metadata, and an MCAP file that the mcap reader validates."""
from __future__ import annotations

import io
import zlib
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader
from mcap.records import Chunk
from mcap.stream_reader import CRCValidationError, StreamReader
from rosbags.highlevel import AnyReader

from msg_adapters.typestore import typestore
from stmot_ros.bags import BagError, BagWriter
from stmot_ros.bags import topics as T
from stmot_ros.bags import writer as bag_writer
from stmot_ros.bags.write_behind import WriteBehindFile

TIME = "builtin_interfaces/msg/Time"


def time_cdr(sec: int, nsec: int = 0) -> bytes:
    store = typestore()
    return bytes(store.serialize_cdr(store.types[TIME](sec=sec, nanosec=nsec), TIME))


def only(path: Path) -> list[str]:
    return sorted(p.name for p in path.iterdir())


def test_bag_appears_only_when_complete(tmp_path: Path) -> None:
    out = tmp_path / "out"
    w = BagWriter(out / "b")
    with w:
        c = w.add_topic("/t", TIME, T.STREAM_QOS)
        w.write(c, 10, time_cdr(1))
        (partial,) = out.iterdir()
        assert partial.name.startswith(".b.partial-") and not (out / "b").exists()
        assert only(partial) == ["b"]
    assert only(out) == ["b"] and only(out / "b") == ["b.mcap", "metadata.yaml"]
    with AnyReader([out / "b"]) as r:
        ((conn, stamp, raw),) = list(r.messages())
        assert (conn.topic, stamp, r.deserialize(raw, TIME).sec) == ("/t", 10, 1)


def test_error_inside_leaves_nothing(tmp_path: Path) -> None:
    with pytest.raises(RuntimeError):
        with BagWriter(tmp_path / "b") as w:
            c = w.add_topic("/t", TIME, T.STREAM_QOS)
            w.write(c, 10, time_cdr(1))
            raise RuntimeError("boom")
    assert only(tmp_path) == []


def test_keyboard_interrupt_leaves_the_old_bag(tmp_path: Path) -> None:
    with BagWriter(tmp_path / "b") as w:
        w.write(w.add_topic("/t", TIME, T.STREAM_QOS), 10, time_cdr(1))
    before = (tmp_path / "b" / "b.mcap").read_bytes()
    with pytest.raises(KeyboardInterrupt):
        with BagWriter(tmp_path / "b", overwrite=True) as w:
            w.write(w.add_topic("/t", TIME, T.STREAM_QOS), 10, time_cdr(2))
            raise KeyboardInterrupt
    assert only(tmp_path) == ["b"] and (tmp_path / "b" / "b.mcap").read_bytes() == before


@pytest.mark.parametrize("size, stage", [(2 << 20, "cannot write"), (100, "cannot finish bag")])
def test_disk_error_is_a_bag_error_and_cleans_up(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, size: int,
                                                 stage: str) -> None:
    """A full disk (writes to /dev/full fail with ENOSPC), through the write-behind thread: a chunk written by a
    flush, or the file's end when finishing it."""
    if not Path("/dev/full").exists():
        pytest.skip("no /dev/full on this system")
    monkeypatch.setattr(bag_writer, "_open_output", lambda path: WriteBehindFile(open("/dev/full", "wb")))  # noqa: SIM115
    with pytest.raises(BagError, match=f"{stage}: .*No space left"):
        with BagWriter(tmp_path / "out" / "b") as w:
            c = w.add_topic("/t", "sensor_msgs/msg/CompressedImage", T.STREAM_QOS)
            w.write(c, 1, [b"prefix", b"x" * size])
            if size > bag_writer.CHUNK_BYTES:
                w.flush()  # the message closed a chunk; the flush waits for its write
    assert only(tmp_path / "out") == []


def test_metadata_yaml_is_what_metadata_returns(tmp_path: Path) -> None:
    w = BagWriter(tmp_path / "b")
    with w:
        a = w.add_topic("/a", TIME, T.STREAM_QOS)
        b = w.add_topic("/tf_static", "tf2_msgs/msg/TFMessage", T.LATCHED_QOS)
        w.write(a, 5, time_cdr(1))
        w.write(a, 9, time_cdr(2))
        w.set_custom_data({"k": "true", "e": "", "n": "25.0", "weird": 'a: "b"\n#c'})
        meta = w.metadata()
    doc = yaml.safe_load((tmp_path / "b" / "metadata.yaml").read_text())
    assert doc == {"rosbag2_bagfile_information": meta}
    assert meta["custom_data"] == {"k": "true", "e": "", "n": "25.0", "weird": 'a: "b"\n#c'}
    assert meta["duration"] == {"nanoseconds": 4} and meta["starting_time"] == {"nanoseconds_since_epoch": 5}
    assert [t["message_count"] for t in meta["topics_with_message_count"]] == [2, 0]
    assert meta["topics_with_message_count"][1]["topic_metadata"]["offered_qos_profiles"][0]["durability"] == \
        "transient_local"
    assert b.msgtype == "tf2_msgs/msg/TFMessage"


def test_misuse_is_reported(tmp_path: Path) -> None:
    with pytest.raises(BagError, match="values must be strings"):
        with BagWriter(tmp_path / "b") as w:
            w.set_custom_data({"n": 3})  # type: ignore[dict-item]
    with pytest.raises(BagError, match="added twice"):
        with BagWriter(tmp_path / "b") as w:
            w.add_topic("/a", TIME, T.STREAM_QOS)
            w.add_topic("/a", TIME, T.STREAM_QOS)
    with pytest.raises(BagError, match="unknown message type 'nope/msg/Nope'"):
        with BagWriter(tmp_path / "b") as w:
            w.add_topic("/a", "nope/msg/Nope", T.STREAM_QOS)
    with BagWriter(tmp_path / "c") as other:
        foreign = other.add_topic("/a", TIME, T.STREAM_QOS)
    with pytest.raises(BagError, match="was not added to this bag"):
        with BagWriter(tmp_path / "b") as w:
            w.write(foreign, 1, time_cdr(1))
    assert only(tmp_path) == ["c"]


def write_bag(path: Path, sizes: list[int]) -> bytes:
    """A bag of two topics, a Time and a CompressedImage (given as parts) per step; its MCAP bytes."""
    with BagWriter(path) as w:
        img = w.add_topic("/img", "sensor_msgs/msg/CompressedImage", T.STREAM_QOS)
        t = w.add_topic("/t", TIME, T.STREAM_QOS)
        for i, n in enumerate(sizes):
            w.write_many(1000 + i, [(t, time_cdr(i)), (img, [b"head", bytes([i % 251]) * n])])
    return (path / f"{path.name}.mcap").read_bytes()


@pytest.mark.parametrize("sizes", [[10], [300_000] * 9, [70_000, 5, 1_200_000, 17, 3]])
def test_mcap_file_validates_and_holds_the_messages(tmp_path: Path, sizes: list[int]) -> None:
    data = write_bag(tmp_path / "a" / "bag", sizes)
    assert data == write_bag(tmp_path / "b" / "bag", sizes)  # deterministic
    reader = make_reader(io.BytesIO(data), validate_crcs=True)
    header, summary = reader.get_header(), reader.get_summary()
    assert header.profile == "ros2" and header.library.startswith("mcap-python/")
    assert summary is not None and summary.statistics.message_count == 2 * len(sizes)
    chunks = [r for r in StreamReader(io.BytesIO(data), emit_chunks=True).records if isinstance(r, Chunk)]
    assert len(chunks) == len(summary.chunk_indexes) >= sum(sizes) // bag_writer.CHUNK_BYTES
    assert all(c.compression == "" and c.uncompressed_crc == zlib.crc32(c.data) for c in chunks)
    store = typestore()
    for ch in summary.channels.values():
        schema = summary.schemas[ch.schema_id]
        assert (ch.message_encoding, schema.encoding) == ("cdr", "ros2msg")
        assert ch.metadata["topic_type_hash"] == store.hash_rihs01(schema.name)
        assert yaml.safe_load(ch.metadata["offered_qos_profiles"])[0]["depth"] == 10
    got = [(ch.topic, m.log_time, m.publish_time, m.sequence, m.data) for _, ch, m in reader.iter_messages()]
    want = []
    for i, n in enumerate(sizes):
        want += [("/t", 1000 + i, 1000 + i, 0, time_cdr(i)), ("/img", 1000 + i, 1000 + i, 0,
                                                           b"head" + bytes([i % 251]) * n)]
    assert got == want
    assert [(m.name, m.metadata) for m in reader.iter_metadata()] == [("rosbag2", {"ROS_DISTRO": "jazzy"})]


def test_chunk_crcs_are_checked(tmp_path: Path) -> None:
    data = bytearray(write_bag(tmp_path / "bag", [50_000]))
    at = data.index(bytes(1000))  # inside the image's bytes, within the chunk
    data[at + 500] ^= 0xFF
    with pytest.raises(CRCValidationError):
        list(make_reader(io.BytesIO(bytes(data)), validate_crcs=True).iter_messages())


def test_chunks_carry_crcs_and_the_data_section_none(tmp_path: Path) -> None:
    from mcap.records import DataEnd

    from stmot_ros.bags.integrity import scan

    data = write_bag(tmp_path / "bag", [100, 200])
    records = list(StreamReader(io.BytesIO(data), validate_crcs=True, emit_chunks=True).records)
    assert [r.data_section_crc for r in records if isinstance(r, DataEnd)] == [0]
    assert all(r.uncompressed_crc != 0 for r in records if isinstance(r, Chunk))
    found = scan(tmp_path / "bag" / "bag.mcap")
    assert found.damage is None and found.chunks >= 1 and found.chunks_without_crc == 0


def test_crash_safe_writes_flush_whole_chunks(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """With flush_messages, every N messages are a chunk on disk; with flush_interval, poll() (the caller's
    timer) flushes what waits longer than the interval; metadata.yaml of the hidden folder follows them."""
    from stmot_ros.bags.integrity import scan

    clock = [100.0]
    monkeypatch.setattr(bag_writer.time, "monotonic", lambda: clock[0])
    w = BagWriter(tmp_path / "b", flush_messages=4, flush_interval=1.0)
    w.open()
    try:
        t = w.add_topic("/t", TIME, T.STREAM_QOS)
        hidden = w.partial_folder
        assert hidden is not None and only(hidden) == ["b.mcap", "metadata.yaml"]
        meta = yaml.safe_load((hidden / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        assert meta["message_count"] == 0 and meta["custom_data"]["stmot.complete"] == "false"
        assert [x["topic_metadata"]["name"] for x in meta["topics_with_message_count"]] == ["/t"]
        for i in range(6):
            w.write(t, 10 + i, time_cdr(i))
        assert w.flushes == 1 and scan(hidden / "b.mcap").messages == 4  # what a kill would leave
        assert not w.poll()  # the two waiting messages are not a second old yet
        clock[0] += 1.0
        assert w.poll() and w.flushes == 2 and scan(hidden / "b.mcap").messages == 6
        meta = yaml.safe_load((hidden / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        assert meta["message_count"] == 6 and meta["duration"]["nanoseconds"] == 5
        w.write(t, 20, time_cdr(7))
        clock[0] += 1.5
        w.write(t, 21, time_cdr(8))  # the write path flushes too, once the oldest waiting one is 1 s old
        assert w.flushes == 3
    finally:
        w.close()
    meta = yaml.safe_load((tmp_path / "b" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["message_count"] == 8 and "stmot.complete" not in meta["custom_data"]
    assert scan(tmp_path / "b" / "b.mcap").damage is None


def test_stale_partial_folders_are_reported_not_deleted(tmp_path: Path) -> None:
    stale = tmp_path / ".b.partial-deadbeef"
    (stale / "b").mkdir(parents=True)
    said: list[str] = []
    with BagWriter(tmp_path / "b", on_warning=said.append) as w:
        w.add_topic("/t", TIME, T.STREAM_QOS)
    assert w.stale == [stale] and stale.is_dir()
    (line,) = said
    assert str(stale) in line and "stmot reindex" in line


def test_keep_on_failure_keeps_the_hidden_folder(tmp_path: Path) -> None:
    w = BagWriter(tmp_path / "b", keep_on_failure=True, flush_messages=1)
    w.open()
    t = w.add_topic("/t", TIME, T.STREAM_QOS)
    w.write(t, 1, time_cdr(1))
    hidden = w.partial_folder
    (tmp_path / "b").mkdir()
    (tmp_path / "b" / "x.txt").write_text("not a bag")  # appears meanwhile: the bag cannot be moved there
    with pytest.raises(BagError, match=f"output bag exists.*the finished bag is kept at {hidden}"):
        w.close()
    assert (hidden / "b.mcap").is_file() and (hidden / "metadata.yaml").is_file()
