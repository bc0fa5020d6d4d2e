"""benchmarks/peers_kitti.py on a tiny KITTI folder written by hand: a peer's per-class tracks become valid KITTI
results files, scored by Kitti2DBox; bad input is one line and exit code 2."""
from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from benchmarks import peers_kitti
from benchmarks.peers.registry import peers
from benchmarks.peers.scores import POINTRCNN_MAP
from stmot_ros.kitti.dataset import KITTI_CLASSES, KittiDetections, find_kitti_sequences
from stmot_ros.kitti.results import read_kitti_results
from test.kitti.conftest import write_tiny_kitti


def _sort() -> object:
    return next(p for p in peers("kitti", with_norfair=False) if p.name == "SORT")


def test_class_frames_map_logits_per_class(tmp_path: Path) -> None:
    seq, = find_kitti_sequences(write_tiny_kitti(tmp_path))
    car = peers_kitti.class_frames(seq, "car", POINTRCNN_MAP)
    assert len(car) == seq.num_frames == 4
    assert car[0][1] == pytest.approx([1 / (1 + math.exp(-8.5)), 1 / (1 + math.exp(0.5))])
    assert [len(b) for b, _ in car] == [2, 0, 0, 0]  # frame 2's zero-width box is dropped by the reader
    ped = peers_kitti.class_frames(seq, "pedestrian", POINTRCNN_MAP)
    assert ped[0][0].tolist() == [[400.0, 120.0, 30.0, 80.0]]


def test_class_frames_can_give_the_peers_our_cross_class_suppression() -> None:
    """A cyclist also reported as a pedestrian (IoU 0.82): with class_nms_iou 0.5 the peers see only the
    cyclist, as our tracker does; a cyclist below min_confidence (raw) suppresses nothing."""
    boxes = np.array([[100.0, 100, 40, 80], [104.0, 100, 40, 80]])
    classes = np.array(["cyclist", "pedestrian"])
    seq = SimpleNamespace(detections=[KittiDetections(boxes, np.array([6.0, 5.0]), classes),
                                      KittiDetections(boxes, np.array([1.5, 5.0]), classes)])
    ped = peers_kitti.class_frames(seq, "pedestrian", POINTRCNN_MAP, 0.5, 2.0)  # type: ignore[arg-type]
    assert [len(b) for b, _ in ped] == [0, 1]
    assert [len(b) for b, _ in peers_kitti.class_frames(seq, "cyclist", POINTRCNN_MAP, 0.5, 2.0)] == [1, 1]
    assert [len(b) for b, _ in peers_kitti.class_frames(seq, "pedestrian", POINTRCNN_MAP)] == [1, 1]  # off


def test_class_frames_can_give_the_peers_our_box_width_correction(tmp_path: Path) -> None:
    """pedestrian=0.5: the 30 px wide pedestrian box becomes 15 px about its centre; cars keep theirs."""
    seq, = find_kitti_sequences(write_tiny_kitti(tmp_path))
    frames = peers_kitti.frames_by_class(seq, POINTRCNN_MAP, width_scales={"pedestrian": 0.5})
    assert frames["pedestrian"][0][0].tolist() == [[407.5, 120.0, 15.0, 80.0]]
    assert frames["car"][0][0].tolist() == peers_kitti.class_frames(seq, "car", POINTRCNN_MAP)[0][0].tolist()


@pytest.mark.parametrize("item", ["ped=0.6", "pedestrian", "pedestrian=x", "pedestrian=0.05", "car=1 car=2"])
def test_main_refuses_a_bad_box_width_scale_in_one_line(item: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        peers_kitti.main(["--box-width-scale", *item.split()])
    item = item.split()[-1]
    err = capsys.readouterr().err.strip().splitlines()
    assert exc.value.code == 2 and item in err[-1] and "--box-width-scale" in err[-1]


def test_sort_on_a_tiny_folder_writes_valid_results_with_ids_unique_over_classes(tmp_path: Path) -> None:
    root = write_tiny_kitti(tmp_path / "kitti")
    seq, = find_kitti_sequences(root)
    frames = {c: peers_kitti.class_frames(seq, c, POINTRCNN_MAP) for c in KITTI_CLASSES}
    sort = _sort()
    tracks = peers_kitti.peer_tracks(sort, sort.defaults, frames, seq.frame_rate)
    out = tmp_path / "out"
    scores = peers_kitti.score_tracks(root, [seq.name], {seq.name: tracks}, out)
    back = read_kitti_results(out / "0001.txt", seq.num_frames)
    # SORT reports every detection of the first min_hits frames: frame 0's two cars and one pedestrian, at the
    # detection boxes (its first Kalman state), nothing later (no more detections)
    assert back.frames.tolist() == [0, 0, 0]
    assert sorted(zip(back.classes.tolist(), back.ids.tolist())) == [("car", 0), ("car", 1), ("pedestrian", 2)]
    np.testing.assert_allclose(back.boxes[back.classes == "pedestrian"], [[400.0, 120.0, 30.0, 80.0]], atol=1e-6)
    assert sorted(back.scores[back.classes == "car"].round(6).tolist()) == \
        sorted(round(1 / (1 + math.exp(-s)), 6) for s in (8.5, -0.5))
    # the Car track (id 7) is labelled in 4 frames and found in frame 0 only: 1 TP, 3 FN; the second car box
    # matches nothing (1 FP); no pedestrian is labelled (the pedestrian box is 1 FP)
    car = scores["car"]["combined"]
    assert (car["FN"], car["FP"], car["IDS"]) == (3, 1, 0)
    assert car["MOTA"] == pytest.approx(100.0 * (1 - (3 + 1) / 4))
    assert set(scores) == {"car", "pedestrian"}


def test_main_names_a_missing_folder_in_one_line_and_exits_2(tmp_path: Path,
                                                               capsys: pytest.CaptureFixture[str]) -> None:
    code = peers_kitti.main(["--kitti", str(tmp_path / "nope")])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1 and str(tmp_path / "nope") in err and "Traceback" not in err


def test_main_refuses_an_unknown_preset_before_any_work(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    root = write_tiny_kitti(tmp_path / "kitti")
    code = peers_kitti.main(["--kitti", str(root), "--preset", "nope"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "nope" in err


def test_main_on_a_tiny_folder_writes_json_with_every_peer_and_our_preset(tmp_path: Path) -> None:
    root = write_tiny_kitti(tmp_path / "kitti")
    js = tmp_path / "r.json"
    code = peers_kitti.main(["--kitti", str(root), "--json", str(js), "--fps-sequence", "0001", "--repeats", "1",
                             "--out", str(tmp_path / "res")])
    assert code == 0
    import json

    data = json.loads(js.read_text())
    names = {r["peer"] for r in data["results"]}
    assert {"SORT", "ByteTrack", "ours"} <= names
    assert {"SORT", "ours default"} <= set(data["fps"])
    assert (tmp_path / "res" / "ours-default" / "0001.txt").is_file()
    assert (tmp_path / "res" / "SORT" / "defaults" / "0001.txt").is_file()
