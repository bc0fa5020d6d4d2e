"""benchmarks/kitti_misses.py on a tiny KITTI folder written by hand: each label in the band it belongs to."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from benchmarks import kitti_misses
from stmot_ros.kitti.dataset import find_kitti_sequences
from stmot_ros.kitti.results import KittiTracks, read_kitti_results, write_kitti_results
from test.kitti.conftest import label_line, write_tiny_kitti


def test_every_label_lands_in_its_band(tmp_path: Path) -> None:
    root = write_tiny_kitti(tmp_path / "kitti")  # Car 7 at (100 + 10 f, 100, 200 + 10 f, 180), frames 0-3
    labels = root / "label_02" / "0001.txt"
    labels.write_text(labels.read_text()
                      + label_line(0, 9, "Car", (500, 50, 560, 90), occluded=3) + "\n"      # not counted
                      + label_line(1, 8, "Car", (400, 50, 450, 90), occluded=1) + "\n")     # never detected
    dets = root / "det/pointrcnn/Car/0001.txt"  # frame 0: 8.5 on car 7 (and a far one at -0.5), already there
    dets.write_text(dets.read_text()
                    + "1,2,110.0,100.0,210.0,180.0,1.5,1.5,1.6,3.9,1.0,1.6,20.0,-1.57,-1.5\n"   # low only
                    + "2,2,120.0,100.0,220.0,180.0,3.0,1.5,1.6,3.9,1.0,1.6,20.0,-1.57,-1.5\n"   # reported
                    + "3,2,130.0,100.0,230.0,180.0,5.0,1.5,1.6,3.9,1.0,1.6,20.0,-1.57,-1.5\n")  # after one
    out = tmp_path / "r"
    out.mkdir()
    write_kitti_results(out / "0001.txt", KittiTracks(np.array([2]), np.array([1]), np.array(["car"]),
                                                      np.array([[120.0, 100.0, 100.0, 80.0]]), np.array([3.0])))
    seq, = find_kitti_sequences(root)
    counts = kitti_misses.misses(seq, read_kitti_results(out / "0001.txt", seq.num_frames), "car", 1.0, 2.0)
    assert counts == {"found": 1, "missed, high detection after none": 1, "missed, low detection only": 1,
                      "missed, high detection after one": 1, "missed, no detection": 1,
                      "no detection, occluded 1": 1}


def test_a_missing_results_file_is_one_line_and_exit_2(tmp_path: Path, capsys) -> None:
    root = write_tiny_kitti(tmp_path / "kitti")
    assert kitti_misses.main([str(tmp_path / "none"), "--kitti", str(root)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("kitti_misses: ") and "0001.txt" in err[0]
