"""info: what ros2 bag info (Jazzy) prints."""
from __future__ import annotations

import time
from pathlib import Path

import pytest

from stmot_ros.bags import BagError, ConvertOptions, bag_info, convert_sequence
from stmot_ros.cli import main

from .conftest import SeqFactory


@pytest.fixture
def utc(monkeypatch: pytest.MonkeyPatch):
    monkeypatch.setenv("TZ", "UTC")
    time.tzset()
    yield
    monkeypatch.undo()
    time.tzset()


def test_info_prints_what_ros2_bag_info_prints(make_seq: SeqFactory, tmp_path: Path, utc: None,
                                               capsys: pytest.CaptureFixture) -> None:
    res = convert_sequence(make_seq(frames=6, fps=25), tmp_path / "out",
                           ConvertOptions(start_ns=1_420_070_400_123_456_789))
    info = bag_info(res.bag)
    size = (res.bag / "SEQ-01.mcap").stat().st_size
    assert info.size_bytes == size and info.message_count == 31 and info.duration_ns == 200_000_000
    assert main(["info", str(res.bag)]) == 0
    out = capsys.readouterr().out
    assert out == info.format()
    assert out.splitlines() == [
        "",
        "Files:             SEQ-01.mcap",
        f"Bag size:          {size / 1024:.1f} KiB",
        "Storage id:        mcap",
        "ROS Distro:        jazzy",
        "Duration:          0.200000000s",
        "Start:             Jan  1 2015 00:00:00.123456789 (1420070400.123456789)",
        "End:               Jan  1 2015 00:00:00.323456789 (1420070400.323456789)",
        "Messages:          31",
        "Topic information: Topic: /camera/camera_info | Type: sensor_msgs/msg/CameraInfo | Count: 6 | "
        "Serialization Format: cdr",
        "                   Topic: /camera/image_raw/compressed | Type: sensor_msgs/msg/CompressedImage | "
        "Count: 6 | Serialization Format: cdr",
        "                   Topic: /detections | Type: vision_msgs/msg/Detection2DArray | Count: 6 | "
        "Serialization Format: cdr",
        "                   Topic: /ground_truth | Type: vision_msgs/msg/Detection2DArray | Count: 6 | "
        "Serialization Format: cdr",
        "                   Topic: /odom | Type: nav_msgs/msg/Odometry | Count: 6 | Serialization Format: cdr",
        "                   Topic: /tf_static | Type: tf2_msgs/msg/TFMessage | Count: 1 | Serialization Format: cdr",
        "Service:           0",
        "Service information: ",
    ]
    assert info.custom_data["stmot.sequence"] == "SEQ-01"


def test_sizes_are_formatted_like_rosbag2() -> None:
    from stmot_ros.bags.info import _size
    assert [_size(n) for n in (0, 1023, 1024, 1536, 5 * 2**20, 3 * 2**30)] == \
        ["0 B", "1023 B", "1.0 KiB", "1.5 KiB", "5.0 MiB", "3.0 GiB"]


def test_info_errors(tmp_path: Path, make_seq: SeqFactory, capsys: pytest.CaptureFixture) -> None:
    with pytest.raises(BagError, match="no metadata.yaml"):
        bag_info(tmp_path)
    assert main(["info", str(tmp_path)]) == 2
    assert "not a rosbag2 bag" in capsys.readouterr().err
    bag = convert_sequence(make_seq(), tmp_path / "out").bag
    (bag / "SEQ-01.mcap").unlink()
    with pytest.raises(BagError, match="SEQ-01.mcap listed in metadata.yaml are missing"):
        bag_info(bag)
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information:\n  version: 9\n")
    with pytest.raises(BagError, match="missing or malformed field 'relative_file_paths'"):
        bag_info(bag)
