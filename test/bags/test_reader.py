"""BagReader and FrameClock."""
from __future__ import annotations

from pathlib import Path

import pytest

from stmot_ros.bags import BagError, BagReader, FrameClock, convert_sequence
from stmot_ros.bags import topics as T

from .conftest import SeqFactory


def test_frame_clock() -> None:
    c = FrameClock(1_000_000_000, 30.0, "given")
    assert [c.frame(1_000_000_000 + round(k * 1e9 / 30)) for k in range(5)] == [1, 2, 3, 4, 5]
    assert c.frame(1_000_000_000 + 40_000_000) == 2  # 1.2 frames: within the 0.25 tolerance
    with pytest.raises(ValueError, match="not on the frame grid"):
        c.frame(1_000_000_000 + 50_000_000)
    with pytest.raises(ValueError, match="before frame 1"):
        c.frame(1_000_000_000 - 33_333_333)
    assert c.frame(1_000_000_000 + 50_000_000, tolerance=0.5) == 3  # 1.5 rounds to even


def test_reader(make_seq: SeqFactory, tmp_path: Path) -> None:
    bag = convert_sequence(make_seq(frames=4, fps=10), tmp_path).bag
    with BagReader(bag) as r:
        assert r.topics[T.DETECTIONS] == ("vision_msgs/msg/Detection2DArray", 4)
        assert r.custom_data["stmot.frame_rate"] == "10.0"
        stamps = [s for s, _ in r.messages(T.CAMERA_INFO)]
        assert stamps == [1_420_070_400_000_000_000 + k * 100_000_000 for k in range(4)]
        clock = r.frame_clock()
        assert (clock.frame_rate, clock.source) == (10.0, "custom_data")
        with pytest.raises(BagError, match="no topic /x"):
            list(r.messages("/x"))
    with pytest.raises(BagError, match="not open"):
        r.topics
    with pytest.raises(BagError, match="not a rosbag2 bag"):
        with BagReader(tmp_path):
            pass


def test_a_damaged_mcap_file_is_a_damage_naming_the_offset(make_seq: SeqFactory, tmp_path: Path) -> None:
    from stmot_ros.bags.integrity import Damage

    from .formats import flip_bytes, truncate

    bag = convert_sequence(make_seq(frames=4, fps=10), tmp_path).bag
    file = bag / "SEQ-01.mcap"
    original = file.read_bytes()
    flip_bytes(file)  # rosbags alone reads such a chunk without noticing
    with BagReader(bag) as r:  # the summary is intact: opening works
        with pytest.raises(Damage, match=rf"{file}: chunk CRC mismatch .* at byte offset \d+$"):
            list(r.messages(T.DETECTIONS))
    file.write_bytes(original)
    truncate(file, 0.5)
    with pytest.raises(Damage, match="without a footer"):
        with BagReader(bag):
            pass
