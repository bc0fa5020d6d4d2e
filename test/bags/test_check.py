"""check: every record of each data file read; OK or the first damaged offset, for MCAP, SQLite 3 and ROS 1."""
from __future__ import annotations

from pathlib import Path

from stmot_ros.bags import convert_sequence
from stmot_ros.bags.check import check_bag

from .conftest import SeqFactory
from .formats import flip_bytes, rewrite_bag


def test_check_of_an_mcap_bag(make_seq: SeqFactory, tmp_path: Path) -> None:
    bag = convert_sequence(make_seq(frames=4), tmp_path / "out").bag
    (ok,) = check_bag(bag)
    assert ok.problem is None and ok.path == bag / "SEQ-01.mcap" and "21 messages" in ok.detail
    (ok_file,) = check_bag(bag / "SEQ-01.mcap")
    assert ok_file.problem is None
    flip_bytes(bag / "SEQ-01.mcap")
    (bad,) = check_bag(bag)
    assert bad.problem is not None and bad.line().startswith(f"{bag / 'SEQ-01.mcap'}: DAMAGED: chunk CRC mismatch")


def test_check_of_sqlite_and_ros1_bags(make_seq: SeqFactory, tmp_path: Path) -> None:
    bag = convert_sequence(make_seq(frames=4), tmp_path / "out").bag
    db3 = rewrite_bag(bag, tmp_path / "db3" / "SEQ-01", "sqlite3")
    (ok,) = check_bag(db3)
    assert ok.problem is None and "no checksums" in ok.detail
    data = (db3 / "SEQ-01.db3").read_bytes()
    (db3 / "SEQ-01.db3").write_bytes(data[:100] + bytes(len(data) - 100))  # pages zeroed
    (bad,) = check_bag(db3)
    assert bad.problem is not None
    ros1 = rewrite_bag(bag, tmp_path / "SEQ-01.bag", "ros1")
    (ok,) = check_bag(ros1)
    assert ok.problem is None and "21 messages" in ok.detail
    data = ros1.read_bytes()
    ros1.write_bytes(data[: len(data) // 2])
    (bad,) = check_bag(ros1)
    assert bad.problem is not None and bad.problem.startswith("cannot read a ROS 1 bag")
