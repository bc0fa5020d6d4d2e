"""``stmot track`` / ``stmot eval`` on a KITTI tracking folder, through the command line."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from stmot_ros.cli import main
from stmot_ros.kitti.results import read_kitti_results


def test_track_then_eval_one_sequence(kitti: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "res"
    assert main(["track", str(kitti), "--sequences", "0017", "-o", str(out), "--preset", "vehicle", "-q"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["0017.txt"]
    tracks = read_kitti_results(out / "0017.txt")
    assert len(tracks.frames) > 100 and set(tracks.classes) <= {"car", "pedestrian", "cyclist"}
    assert "pedestrian" in set(tracks.classes)
    capsys.readouterr()
    assert main(["eval", "--gt", str(kitti), "--results", str(out), "--sequences", "0017",
                 "--json", str(tmp_path / "m.json")]) == 0
    table = capsys.readouterr().out
    assert "car" in table and "pedestrian" in table and "0017" in table
    scores = json.loads((tmp_path / "m.json").read_text())
    assert scores  # the per-class report as JSON


def test_kitti_options_refused_on_motchallenge_paths(mot15: Path, tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["track", str(mot15 / "TUD-Campus"), "-o", str(tmp_path), "--sequences", "0000"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--sequences applies to a KITTI tracking folder only" in err


def test_an_unknown_sequence_is_one_line(kitti: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["track", str(kitti), "--sequences", "9999", "-o", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "9999" in err
