"""``stmot track --exits``: the exits CSV, from the tracker's exits, on KITTI and on MOTChallenge sequences."""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from stmot_ros.cli import main
from stmot_ros.core.track import TrackExit
from stmot_ros.errors import OutputError
from stmot_ros.exits import COLUMNS, exits_path, write_exits
from test.kitti.conftest import kitti_root


def _exit(track_id: int, label: str | None) -> TrackExit:
    return TrackExit(track_id, 12.3456789, np.array([30.12345, -1.0]), np.array([100.0, 50.004, 20.0, 10.5]),
                     np.array([31.0, -1.25]), 0.123456, label)


def test_rows_by_frame_then_id_with_their_units_rounded(tmp_path: Path) -> None:
    path = tmp_path / "s.exits.csv"
    write_exits(path, [(7, _exit(3, "car")), (2, _exit(9, None)), (7, _exit(1, "car"))])
    lines = path.read_text().splitlines()
    assert lines[0] == ",".join(COLUMNS)
    assert lines[1] == "2,9,,12.345679,30.123,-1.000,100.00,50.00,20.00,10.50,31.000,-1.250,0.1235"
    assert [line.split(",")[:3] for line in lines[2:]] == [["7", "1", "car"], ["7", "3", "car"]]
    write_exits(path, [])
    assert path.read_text() == ",".join(COLUMNS) + "\n"


def test_a_folder_in_the_way_is_named(tmp_path: Path) -> None:
    (tmp_path / "s.exits.csv").mkdir()
    with pytest.raises(OutputError, match="s.exits.csv: is a folder"):
        exits_path(tmp_path, "s")


def test_stmot_track_exits_on_kitti_are_the_trackers(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    root = kitti_root()
    if root is None:
        pytest.skip("KITTI data not found: set STMOT_KITTI or place it at ../shared/kitti")
    from stmot_ros.core.config import preset
    from stmot_ros.kitti.dataset import find_kitti_sequences
    from stmot_ros.kitti.tracking import track_kitti_sequence
    assert main(["track", str(root), "--sequences", "0020", "-o", str(tmp_path), "--exits", "-q"]) == 0
    with (tmp_path / "0020.exits.csv").open() as f:
        rows = list(csv.DictReader(f))
    exits: list[tuple[int, TrackExit]] = []
    track_kitti_sequence(find_kitti_sequences(root, ["0020"])[0], preset("default"), exits=exits)
    assert len(rows) == len(exits) > 0
    results = (tmp_path / "0020.txt").read_text().splitlines()
    ever_reported = 0
    for row, (frame, e) in zip(rows, exits):
        assert (int(row["frame"]), int(row["id"]), row["class"]) == (frame, e.track_id, e.label)
        assert float(row["time"]) == pytest.approx(e.time, abs=1e-6)
        assert np.hypot(float(row["x"]) - float(row["outside_x"]), float(row["y"]) - float(row["outside_y"])) \
            < 3.0  # the crossing lies within the exit gate of the first position outside
        # the track's id is that of its rows in the results (if it was reported), which end before the exit frame
        reported = [int(r.split()[0]) for r in results if int(r.split()[1]) == e.track_id]
        assert max(reported, default=-1) < frame
        ever_reported += bool(reported)
    assert ever_reported, "no exit id is one of the results' ids"


def test_stmot_track_exits_without_calibration_warns_and_writes_the_header(
        mot15: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["track", str(mot15 / "TUD-Campus"), "-o", str(tmp_path), "--exits", "-q"]) == 0
    assert (tmp_path / "TUD-Campus.exits.csv").read_text() == ",".join(COLUMNS) + "\n"
    assert "no calibration sidecar, so no world placement and no exits" in capsys.readouterr().err


def test_stmot_track_exits_on_kitti_without_poses_warns_and_writes_the_header(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from test.kitti.conftest import write_tiny_kitti
    root = write_tiny_kitti(tmp_path / "k")
    import shutil
    shutil.rmtree(root / "poses")
    assert main(["track", str(root), "-o", str(tmp_path / "out"), "--exits", "-q"]) == 0
    assert (tmp_path / "out" / "0001.exits.csv").read_text() == ",".join(COLUMNS) + "\n"
    assert "sequence 0001: no poses/0001.txt, so no world placement and no exits" in capsys.readouterr().err
