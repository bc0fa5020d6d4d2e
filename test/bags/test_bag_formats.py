"""``stmot info`` and ``stmot export`` read every bag format: TUD-Campus converted to MCAP, and rewritten by
rosbags-convert into a rosbag2 SQLite 3 bag and a ROS 1 bag (see :mod:`test.bags.formats`), give the same topics,
counts and exported rows; bad files of the new formats give one error line and exit code 2."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag1 import Reader as Reader1
from rosbags.typesys import Stores, get_typestore

from stmot_ros.bags import BagError, BagReader, bag_info, read_topic_rows
from stmot_ros.bags import topics as T
from stmot_ros.bags.info import locate_bag
from stmot_ros.cli import main
from test.bags.formats import bad_bag_files, campus_bags, rewrite_bag

OTHERS = ("mcap-file", "sqlite3", "sqlite3-file", "ros1")
STORAGE = {"mcap-file": "mcap", "sqlite3": "sqlite3", "sqlite3-file": "sqlite3", "ros1": "rosbag1"}


@pytest.fixture(scope="module")
def bags(mot15: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    return campus_bags(mot15, tmp_path_factory.mktemp("formats"))


def _topics(path: Path) -> dict[str, tuple[str, int]]:
    return {t.name: (t.msgtype, t.count) for t in bag_info(path).topics}


def test_rewritten_bags_exist_as_expected(bags: dict[str, Path]) -> None:
    assert sorted(p.name for p in bags["sqlite3"].iterdir()) == ["TUD-Campus.db3", "metadata.yaml"]
    assert bags["ros1"].is_file() and bags["ros1"].suffix == ".bag"
    assert {k: locate_bag(p).format for k, p in bags.items()} == \
        {"mcap": "rosbag2", "mcap-file": "rosbag2", "sqlite3": "rosbag2", "sqlite3-file": "rosbag2",
         "ros1": "rosbag1"}
    with pytest.raises(ValueError, match="must end in .bag"):
        rewrite_bag(bags["mcap"], bags["ros1"].with_suffix(".ros1"), "ros1")


TF_MESSAGE_MD5 = "94810edda583a504dfda3829e70d7eec"  # tf2_msgs/TFMessage in ROS 1 (rosmsg md5 tf2_msgs/TFMessage)


def test_ros1_bag_keeps_every_type_and_latches_tf_static(bags: dict[str, Path]) -> None:
    """vision_msgs, tf2_msgs ... all converted; /tf_static latched; the ROS 1 definitions have Header.seq and
    the MD5 sums of ROS 1 Noetic's own definitions (CameraInfo with D, K, R, P)."""
    noetic = get_typestore(Stores.ROS1_NOETIC)
    with Reader1(bags["ros1"]) as r:
        conns = {c.topic: c for c in r.connections}
        assert {t: (c.msgtype, c.msgcount) for t, c in conns.items()} == _topics(bags["mcap"])
        assert {t: c.ext.latching for t, c in conns.items()} == {t: int(t == T.TF_STATIC) for t in conns}
        for topic, c in conns.items():
            assert "uint32 seq" in c.msgdef.data, topic
            if c.msgtype in noetic.fielddefs:  # not tf2_msgs and vision_msgs, which rosbags' Noetic store lacks
                assert c.digest == noetic.generate_msgdef(c.msgtype)[1], topic
    assert "\nfloat64[9] K\n" in conns[T.CAMERA_INFO].msgdef.data
    assert conns[T.TF_STATIC].digest == TF_MESSAGE_MD5
    assert conns[T.DETECTIONS].msgtype == "vision_msgs/msg/Detection2DArray"


@pytest.mark.parametrize("fmt", OTHERS)
def test_info_gives_the_same_topics_and_counts(bags: dict[str, Path], fmt: str,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    original, info = bag_info(bags["mcap"]), bag_info(bags[fmt])
    assert _topics(bags[fmt]) == _topics(bags["mcap"])
    assert (info.message_count, info.start_ns, info.duration_ns) == \
        (original.message_count, original.start_ns, original.duration_ns)
    assert info.storage_id == STORAGE[fmt]
    assert {t.serialization_format for t in info.topics} == {"ros1" if fmt == "ros1" else "cdr"}
    assert main(["info", str(bags[fmt])]) == 0
    out = capsys.readouterr().out
    for name, (msgtype, count) in _topics(bags["mcap"]).items():
        assert f"Topic: {name} | Type: {msgtype} | Count: {count} | " in out
    assert "Messages:          356" in out and "Duration:          2.800000000s" in out


@pytest.mark.parametrize("topic", [T.GROUND_TRUTH, T.DETECTIONS])
@pytest.mark.parametrize("fmt", OTHERS)
def test_export_gives_the_same_rows(bags: dict[str, Path], fmt: str, topic: str) -> None:
    want, n_want, clock_want, _ = read_topic_rows(bags["mcap"], topic)
    got, n_got, clock, remap = read_topic_rows(bags[fmt], topic)
    assert n_got == n_want == 71 and not remap
    assert got.shape == want.shape and np.array_equal(got, want)
    assert (clock.start_ns, clock.frame_rate) == (clock_want.start_ns, clock_want.frame_rate) == \
        (1_420_070_400_000_000_000, 25.0)
    # stmot's custom_data lives in the original's metadata.yaml only (rosbags-convert does not carry it over)
    assert clock_want.source == "custom_data"
    assert clock.source == ("custom_data" if fmt == "mcap-file" else "camera_info")


@pytest.mark.parametrize("fmt", ["sqlite3", "ros1"])
def test_export_command_writes_the_same_file(bags: dict[str, Path], fmt: str, tmp_path: Path) -> None:
    assert main(["export", str(bags["mcap"]), "--topic", T.GROUND_TRUTH, "-o", str(tmp_path / "a.txt")]) == 0
    assert main(["export", str(bags[fmt]), "--topic", T.GROUND_TRUTH, "-o", str(tmp_path / "b.txt")]) == 0
    text = (tmp_path / "b.txt").read_text()
    assert text == (tmp_path / "a.txt").read_text() and len(text.splitlines()) > 300


def test_ros1_messages_keep_their_ros1_fields(bags: dict[str, Path]) -> None:
    with BagReader(bags["ros1"]) as r:
        assert r.format == "rosbag1" and r.custom_data == {}
        stamp, msg = next(r.messages(T.CAMERA_INFO))
        assert stamp == 1_420_070_400_000_000_000 and msg.header.seq == 0
        assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (1_420_070_400, 0)


def _one_error_line(err: str, command: str, path: Path) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith(f"stmot {command}: error: {path}: "), err
    return lines[0]


def test_bad_files_of_the_new_formats(bags: dict[str, Path], tmp_path: Path,
                                      capsys: pytest.CaptureFixture[str]) -> None:
    bad = bad_bag_files(tmp_path, bags["ros1"])
    cases = [(bad["truncated"], "cannot read a ROS 1 bag"), (bad["not_db"], "cannot read a SQLite 3 file")]
    for path, why in cases:
        with pytest.raises(BagError, match=why):
            bag_info(path)
        with pytest.raises(BagError, match=why):
            read_topic_rows(path, T.GROUND_TRUTH)
        assert main(["info", str(path)]) == 2
        assert why in _one_error_line(capsys.readouterr().err, "info", path)
        assert main(["export", str(path), "--topic", T.GROUND_TRUTH, "-o", str(tmp_path / "x.txt")]) == 2
        assert why in _one_error_line(capsys.readouterr().err, "export", path)
    assert not (tmp_path / "x.txt").exists()
    other = bad["other"]
    assert main(["info", str(other)]) == 2
    assert "not a bag; expected a rosbag2 folder" in _one_error_line(capsys.readouterr().err, "info", other)
