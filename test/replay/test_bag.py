"""The played side of a bag (:mod:`stmot_ros.replay.bag`): locating and opening it, the played topics with
their types, QoS and published names, remaps, and each error naming the bag and topic. The other formats
(SQLite 3, ROS 1) are in ``test_bag_formats.py``; the ``custom_data`` a recording gets. No ROS traffic."""
from __future__ import annotations

from pathlib import Path

import pytest
from rclpy.qos import DurabilityPolicy, HistoryPolicy, ReliabilityPolicy
from rosbags.interfaces import QosDurability, QosReliability

from stmot_ros.replay import ReplayError
from stmot_ros.replay.bag import _ros1_qos, locate, open_reader, parse_remaps, played_topics, recording_metadata
from test.replay.bags import DETS, IMAGE, TF_STATIC, BagInfo, make_unknown_type_bag


def test_parse_remaps() -> None:
    assert parse_remaps([]) == {}
    assert parse_remaps(["/a:=/b", " /c := /d "]) == {"/a": "/b", "/c": "/d"}
    for bad in ("/a=/b", ":=/b", "/a:=", "/a:= "):
        with pytest.raises(ReplayError, match="expected OLD:=NEW"):
            parse_remaps([bad])


def test_locate_names_the_bag(bag30: BagInfo, tmp_path: Path) -> None:
    assert locate(bag30.path) == (bag30.path, "rosbag2")
    with pytest.raises(ReplayError, match=f"bag {tmp_path / 'nope'}: not found"):
        locate(tmp_path / "nope")
    with pytest.raises(ReplayError, match="not a rosbag2 bag"):
        open_reader(tmp_path)


def test_open_reader_reads_the_bag(bag30: BagInfo) -> None:
    reader = open_reader(bag30.path)
    try:
        assert reader.format == "rosbag2" and reader.message_count == 61
        assert sorted(c.topic for c in reader.connections) == sorted([IMAGE, DETS, TF_STATIC])
        assert reader.duration == reader.end_time - reader.start_time > 0
        image = next(c for c in reader.connections if c.topic == IMAGE)
        got = [bytes(raw) for _, _, raw in reader.messages(connections=[image])]
        assert got == bag30.payloads[IMAGE]
        times = [t for _, t, _ in reader.messages()]
        assert times == sorted(times) and len(times) == 61
        foreign = type(image)(999, "/x", image.msgtype, "", "", 0, image.ext, image.owner)
        with pytest.raises(ReplayError, match="connection .* is not one of this bag's"):
            list(reader.messages(connections=[foreign]))
    finally:
        reader.close()
        reader.close()  # idempotent


def test_played_topics_types_qos_and_remaps(bag30: BagInfo) -> None:
    reader = open_reader(bag30.path)
    try:
        topics = {t.name: t for t in played_topics(reader, bag30.path, [], {DETS: "/d2"})}
        assert list(topics) == [IMAGE, DETS, TF_STATIC]
        image, dets, tf = topics[IMAGE], topics[DETS], topics[TF_STATIC]
        assert (image.out, image.msgtype, image.count, image.header) == (IMAGE, "sensor_msgs/msg/Image", 30, True)
        assert dets.out == "/d2" and dets.cls.__name__ == "Detection2DArray"
        assert image.qos.reliability == ReliabilityPolicy.BEST_EFFORT and image.qos.depth == 5  # as recorded
        assert dets.qos.reliability == ReliabilityPolicy.RELIABLE
        assert tf.qos.durability == DurabilityPolicy.TRANSIENT_LOCAL and tf.qos.history == HistoryPolicy.KEEP_LAST
        only = played_topics(reader, bag30.path, [DETS, DETS], {})
        assert [t.name for t in only] == [DETS]  # each topic once
    finally:
        reader.close()


@pytest.mark.parametrize("topics, remap, message", [
    (["/nope"], {}, "no topic /nope (the bag has /camera/image_raw, /detections, /tf_static)"),
    ([DETS], {IMAGE: "/x"}, "--remap of /camera/image_raw, which is not a played topic (played: /detections)"),
    ([], {DETS: IMAGE}, "several played topics would be published as /camera/image_raw"),
])
def test_played_topics_errors_name_the_bag(bag30: BagInfo, topics: list[str], remap: dict[str, str],
                                           message: str) -> None:
    reader = open_reader(bag30.path)
    try:
        with pytest.raises(ReplayError) as info:
            played_topics(reader, bag30.path, topics, remap)
        assert str(info.value).startswith(f"bag {bag30.path}") and message in str(info.value)
    finally:
        reader.close()


def test_unknown_types_fail_or_are_skipped(tmp_path: Path) -> None:
    bag = make_unknown_type_bag(tmp_path / "unknown")
    reader = open_reader(bag)
    try:
        with pytest.raises(ReplayError, match="topic /thing: unknown message type .*--skip-unknown-types"):
            played_topics(reader, bag, [], {})
        skipped: dict[str, str] = {}
        topics = played_topics(reader, bag, [], {}, skip_unknown_types=True, skipped=skipped)
        assert [t.name for t in topics] == ["/chatter"] and list(skipped) == ["/thing"]
        assert "stmot_nope" in skipped["/thing"]
        with pytest.raises(ReplayError, match="no topic left to play"):
            played_topics(reader, bag, ["/thing"], {}, skip_unknown_types=True)
    finally:
        reader.close()


def test_ros1_topics_get_the_qos_of_ros1_bridge() -> None:
    plain, latched = _ros1_qos(False, 10), _ros1_qos(True, 2)
    assert plain.reliability == latched.reliability == QosReliability.RELIABLE
    assert (plain.durability, plain.depth) == (QosDurability.VOLATILE, 10)
    assert (latched.durability, latched.depth) == (QosDurability.TRANSIENT_LOCAL, 2)


def test_recording_metadata_of_a_converted_bag(mot15: Path, tmp_path: Path) -> None:
    from stmot_ros.bags.conversion import ConvertOptions, convert

    convert([mot15 / "TUD-Campus"], tmp_path, ConvertOptions())
    bag = tmp_path / "TUD-Campus"
    meta = recording_metadata(bag)
    assert meta["stmot.source_bag"] == str(bag.resolve()) and meta["stmot.sequence"] == "TUD-Campus"
    assert float(meta["stmot.frame_rate"]) == pytest.approx(25.0) and int(meta["stmot.start_time_ns"]) > 0


def test_recording_metadata_without_a_frame_clock_warns(bag30: BagInfo, capsys: pytest.CaptureFixture[str]) -> None:
    assert recording_metadata(bag30.path) == {"stmot.source_bag": str(bag30.path.resolve())}
    assert "stmot replay: warning: the recording gets no frame clock" in capsys.readouterr().err


def converted_bag(root: Path) -> Path:
    """A small bag of ``stmot convert`` (chunk CRCs written), from a generated sequence."""
    from stmot_ros.bags import convert_sequence
    from test.bags.conftest import write_sequence

    return convert_sequence(write_sequence(root / "data", frames=6), root / "bags").bag


def test_a_damaged_bag_is_one_error_naming_the_file_and_offset(tmp_path: Path) -> None:
    from test.bags.formats import corrupt_summary_length, flip_bytes, truncate

    bag = converted_bag(tmp_path)
    file = bag / "SEQ-01.mcap"
    original = file.read_bytes()
    flip_bytes(file)  # was: played, the flipped bytes published
    reader = open_reader(bag)
    try:
        with pytest.raises(ReplayError, match=rf"bag {bag}: cannot be read: {file}: chunk CRC mismatch .* at byte "
                                              rf"offset \d+$"):
            list(reader.messages())
    finally:
        reader.close()
    file.write_bytes(original)
    at = corrupt_summary_length(file)  # was: an empty reason
    with pytest.raises(ReplayError, match=rf"{file}: summary section CRC mismatch .* at byte offset {at}$"):
        open_reader(bag)
    file.write_bytes(original)
    size = truncate(file, 0.5)
    with pytest.raises(ReplayError, match=rf"{file}: file ends without a footer .* at byte offset {size}$"):
        open_reader(bag)
    file.write_bytes(original)
    reader = open_reader(bag)
    try:
        assert len(list(reader.messages())) == 31  # the whole file plays, read with its CRCs checked
    finally:
        reader.close()


def test_stmot_replay_of_a_truncated_bag_exits_2_with_one_line(tmp_path: Path, domain) -> None:  # noqa: ANN001
    import subprocess
    import sys

    from test.bags.formats import truncate

    bag = converted_bag(tmp_path)
    truncate(bag / "SEQ-01.mcap", 0.5)
    proc = subprocess.run([sys.executable, "-m", "stmot_ros.replay.cli", str(bag), "--rate", "0"],
                          env=domain.env(), capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    (line,) = proc.stderr.strip().splitlines()
    assert line.startswith("stmot replay: error: ") and "without a footer" in line and "byte offset" in line
