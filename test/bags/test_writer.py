"""BagWriter: atomic publication, rosbag2 Jazzy metadata, and MCAP chunks identical to rosbags' own."""
from __future__ import annotations

import errno
import os
from pathlib import Path

import pytest
import yaml
from rosbags.highlevel import AnyReader
from rosbags.rosbag2.enums import CompressionMode
from rosbags.rosbag2.storage_mcap import McapWriter

from msg_adapters.typestore import typestore
from stmot_ros.bags import BagError, BagWriter, FileSlice
from stmot_ros.bags import topics as T
from stmot_ros.bags import mcap_storage as W
from stmot_ros.bags import writer as bag_writer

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


def test_disk_error_is_a_bag_error_and_cleans_up(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    def full(fd: int, part: FileSlice) -> None:
        os.close(part.fd)
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(W, "_send", full)
    src = tmp_path / "img.jpg"
    src.write_bytes(b"x" * (2 << 20))
    with pytest.raises(BagError, match="cannot write: .*No space left"):
        with BagWriter(tmp_path / "out" / "b") as w:
            c = w.add_topic("/t", "sensor_msgs/msg/CompressedImage", T.STREAM_QOS)
            fd = os.open(src, os.O_RDONLY)
            w.write(c, 1, [b"prefix", FileSlice(fd, 0, src.stat().st_size, str(src))])
    assert only(tmp_path / "out") == []


def test_file_slice_that_shrank(tmp_path: Path) -> None:
    src = tmp_path / "img.jpg"
    src.write_bytes(b"y" * 1000)
    with pytest.raises(BagError, match=r"img\.jpg: file shrank"):
        with BagWriter(tmp_path / "out" / "b") as w:
            c = w.add_topic("/t", "sensor_msgs/msg/CompressedImage", T.STREAM_QOS)
            w.write(c, 1, [FileSlice(os.open(src, os.O_RDONLY), 0, 5000, str(src))])
    assert only(tmp_path / "out") == []


def test_descriptors_of_unwritten_slices_are_closed_on_abort(tmp_path: Path) -> None:
    src = tmp_path / "img.jpg"
    src.write_bytes(b"z" * 100)
    fd = os.open(src, os.O_RDONLY)
    with pytest.raises(RuntimeError):
        with BagWriter(tmp_path / "b") as w:
            w.write(w.add_topic("/t", "sensor_msgs/msg/CompressedImage", T.STREAM_QOS), 1, [FileSlice(fd, 0, 100)])
            raise RuntimeError
    with pytest.raises(OSError):
        os.fstat(fd)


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


class _RosbagsChunks(W._McapStorage):
    """rosbags' own write and close_chunk, with our channel metadata: the reference for the chunk bytes."""

    used = False

    def __init__(self, path: Path, compression: CompressionMode) -> None:
        McapWriter.__init__(self, path, compression)
        _RosbagsChunks.used = True

    close_chunk = McapWriter.close_chunk  # type: ignore[assignment]

    def write_many(self, timestamp: int, items: list) -> int:  # type: ignore[override]
        total = 0
        for conn, data in items:
            raw = data if isinstance(data, bytes) else b"".join(bytes(p) for p in data)
            McapWriter.write(self, conn, timestamp, raw)
            total += len(raw)
        return total

    def abort(self) -> None:
        McapWriter.abort(self)


@pytest.mark.parametrize("sizes", [[10], [300_000] * 9, [70_000, 5, 1_200_000, 17, 3]])
def test_chunks_are_byte_identical_to_rosbags(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                              sizes: list[int]) -> None:
    files = []
    for i, n in enumerate(sizes):
        f = tmp_path / f"f{i}"
        f.write_bytes(bytes([i % 251]) * n)
        files.append(f)

    def write(name: str, use_slices: bool) -> bytes:
        with BagWriter(tmp_path / name / "bag") as w:
            img = w.add_topic("/img", "sensor_msgs/msg/CompressedImage", T.STREAM_QOS)
            t = w.add_topic("/t", TIME, T.STREAM_QOS)
            for i, f in enumerate(files):
                data = f.read_bytes()
                part = FileSlice(os.open(f, os.O_RDONLY), 0, len(data)) if use_slices else data
                w.write_many(1000 + i, [(t, time_cdr(i)), (img, [b"head", part])])
        return (tmp_path / name / "bag" / "bag.mcap").read_bytes()

    ours = write("ours", True)
    monkeypatch.setattr(bag_writer, "_McapStorage", _RosbagsChunks)
    reference = write("ref", False)
    assert ours == reference
    assert _RosbagsChunks.used  # the reference really went through rosbags' code
