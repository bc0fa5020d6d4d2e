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


def one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


def test_info_reads_the_file_summary_and_reports_damage(make_seq: SeqFactory, tmp_path: Path,
                                                        capsys: pytest.CaptureFixture) -> None:
    import shutil

    from .formats import corrupt_summary_length, truncate

    bag = convert_sequence(make_seq(frames=6), tmp_path / "out").bag
    file = bag / "SEQ-01.mcap"
    original = file.read_bytes()
    # metadata.yaml that disagrees with the file: the file's statistics are shown, and the difference said
    meta = bag / "metadata.yaml"
    meta.write_text(meta.read_text().replace("message_count: 31", "message_count: 356"))
    assert main(["info", str(bag)]) == 0
    cap = capsys.readouterr()
    assert "Messages:          31" in cap.out and "metadata.yaml says 356 messages" in cap.err
    size = truncate(file, 0.5)  # was "Messages: 356", exit 0
    assert main(["info", str(bag)]) == 2
    line = one_line(capsys.readouterr().err)
    assert str(file) in line and f"at byte offset {size}" in line and "without a footer" in line
    file.write_bytes(b"")
    assert main(["info", str(bag)]) == 2
    assert "empty file" in one_line(capsys.readouterr().err)
    file.write_bytes(original)
    at = corrupt_summary_length(file)
    assert main(["info", str(bag)]) == 2
    assert f"at byte offset {at}" in one_line(capsys.readouterr().err)
    lone = tmp_path / "lone.mcap"
    shutil.copyfile(file, lone)
    assert main(["info", str(lone)]) == 2
    assert f"{lone}: summary section CRC mismatch" in one_line(capsys.readouterr().err)


def test_info_check_reads_every_record(make_seq: SeqFactory, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    from .formats import flip_bytes

    bag = convert_sequence(make_seq(frames=6), tmp_path / "out").bag
    assert main(["info", "--check", str(bag)]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"{bag / 'SEQ-01.mcap'}: OK: ") and "31 messages, all 1 chunk CRCs verified" in out
    at = flip_bytes(bag / "SEQ-01.mcap")  # 64 bytes in the middle: info alone reads only the summary
    assert main(["info", str(bag)]) == 0
    capsys.readouterr()
    assert main(["info", "--check", str(bag)]) == 2
    out = capsys.readouterr().out
    assert "DAMAGED: chunk CRC mismatch" in out and "at byte offset" in out
    assert int(out.rsplit("at byte offset ", 1)[1]) <= at


def test_info_says_a_recording_is_incomplete(make_seq: SeqFactory, tmp_path: Path,
                                            capsys: pytest.CaptureFixture) -> None:
    bag = convert_sequence(make_seq(frames=6), tmp_path / "out").bag
    meta = bag / "metadata.yaml"
    meta.write_text(meta.read_text().replace("  custom_data:\n", "  custom_data:\n    stmot.complete: 'false'\n"
                                             "    stmot.incomplete_reason: node gone\n"))
    assert main(["info", str(bag)]) == 0
    assert "an incomplete recording (node gone)" in capsys.readouterr().err
