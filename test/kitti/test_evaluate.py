"""stmot_ros.kitti.evaluate: scoring KITTI results with TrackEval's Kitti2DBox."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from stmot_ros.errors import EvaluationError
from stmot_ros.kitti.dataset import KittiLabels, find_kitti_sequences
from stmot_ros.kitti.errors import KittiError, KittiEvaluationError
from stmot_ros.kitti.evaluate import KITTI_METRICS, evaluate_kitti, evaluate_kitti_folder
from stmot_ros.kitti.results import KittiTracks, write_kitti_results

from .conftest import label_line, write_tiny_kitti


def tracks(rows: list[tuple[int, int, str, float, float, float, float]]) -> KittiTracks:
    """KittiTracks from (frame, id, class, x1, y1, x2, y2) tuples, score 1."""
    a = np.array([r[3:] for r in rows], float).reshape(-1, 4)
    a[:, 2:] -= a[:, :2]
    return KittiTracks(np.array([r[0] for r in rows], np.int64), np.array([r[1] for r in rows], np.int64),
                       np.array([r[2] for r in rows], "<U10"), a, np.ones(len(rows)))


def car_track(ids: list[int]) -> list[tuple]:
    """The tiny folder's car track (frames 0..3, box (100 + 10 f, 100, 200 + 10 f, 180)) with these ids."""
    return [(f, i, "car", 100 + 10 * f, 100, 200 + 10 * f, 180) for f, i in enumerate(ids)]


def score(root: Path, rows: list[tuple], frames: int = 4) -> dict[str, dict]:
    report = evaluate_kitti({"0001": (root / "label_02" / "0001.txt", frames)}, {"0001": tracks(rows)})
    assert set(report.classes) == {"car", "pedestrian"}
    return {c: s.combined for c, s in report.classes.items()}


def test_perfect_tracks_score_100(tmp_path: Path) -> None:
    car = score(write_tiny_kitti(tmp_path), car_track([3, 3, 3, 3]))["car"]
    assert set(car) == set(KITTI_METRICS)
    assert (car["HOTA"], car["DetA"], car["AssA"], car["MOTA"], car["IDF1"]) == (100.0,) * 5
    assert (car["FP"], car["FN"], car["IDS"], car["MT"]) == (0, 0, 0, 1)


def test_an_id_switch_halfway(tmp_path: Path) -> None:
    car = score(write_tiny_kitti(tmp_path), car_track([3, 3, 4, 4]))["car"]
    # one switch in 4 boxes: MOTA = 1 - 1/4; IDF1 = 2 IDTP / (2 IDTP + IDFP 2 + IDFN 2); every box is a perfect
    # detection (DetA 1) and each id covers half the track (AssA = 2 / (2 + 2 + 0)), so HOTA = sqrt(0.5)
    assert car["IDS"] == 1 and car["MOTA"] == pytest.approx(75.0)
    assert car["IDF1"] == pytest.approx(50.0) and car["DetA"] == pytest.approx(100.0)
    assert car["AssA"] == pytest.approx(50.0) and car["HOTA"] == pytest.approx(100 * math.sqrt(0.5))


def test_a_missed_frame_and_a_false_box(tmp_path: Path) -> None:
    rows = car_track([3, 3, 3, 3])[:3] + [(0, 9, "car", 900, 100, 1000, 200)]
    car = score(write_tiny_kitti(tmp_path), rows)["car"]
    assert (car["FN"], car["FP"], car["IDS"]) == (1, 1, 0) and car["MOTA"] == pytest.approx(50.0)


def test_kitti_rules_distractors_dontcare_and_small_boxes(tmp_path: Path) -> None:
    root = write_tiny_kitti(tmp_path)
    with open(root / "label_02" / "0001.txt", "a") as f:
        f.write(label_line(0, 8, "Van", (300, 100, 400, 180)) + "\n")
        f.write(label_line(0, 9, "Car", (450, 100, 550, 180), truncated=1) + "\n")
        f.write(label_line(1, 10, "Person_sitting", (800, 100, 840, 200)) + "\n")
        f.write(label_line(2, 11, "Car", (450, 100, 550, 180), occluded=3) + "\n")
    rows = car_track([3, 3, 3, 3]) + [
        (0, 20, "car", 300, 100, 400, 180),  # on the Van: a distractor, removed
        (0, 21, "car", 450, 100, 550, 180),  # on a truncated car: removed, and that car is not counted
        (2, 21, "car", 450, 100, 550, 180),  # on a car occluded > 2: the same
        (0, 22, "car", 605, 105, 695, 195),  # inside the DontCare region: removed
        (0, 23, "car", 800, 10, 830, 30),    # 20 px high and unmatched: removed
        (0, 24, "car", 900, 100, 1000, 200),  # a false positive
        (1, 30, "pedestrian", 800, 100, 840, 200),  # on a Person_sitting: a distractor of pedestrian
    ]
    scores = score(root, rows)
    car, ped = scores["car"], scores["pedestrian"]
    assert (car["FP"], car["FN"], car["IDS"]) == (1, 0, 0) and car["MOTA"] == pytest.approx(75.0)
    assert (ped["FP"], ped["FN"]) == (0, 0)


def test_errors_name_the_sequence_or_file(tmp_path: Path) -> None:
    root = write_tiny_kitti(tmp_path)
    gt = {"0001": (root / "label_02" / "0001.txt", 4)}
    assert issubclass(KittiEvaluationError, EvaluationError) and issubclass(KittiEvaluationError, KittiError)
    with pytest.raises(KittiEvaluationError, match="no tracker results for sequence\\(s\\): 0001"):
        evaluate_kitti(gt, {})
    with pytest.raises(KittiEvaluationError, match="sequence 0001: results frame 4 is beyond"):
        evaluate_kitti(gt, {"0001": tracks([(4, 1, "car", 1, 1, 50, 50)])})
    with pytest.raises(KittiEvaluationError, match="cyclist: Kitti2DBox evaluates car and pedestrian"):
        evaluate_kitti(gt, {"0001": tracks([])}, classes=["car", "cyclist"])
    out = tmp_path / "res"
    with pytest.raises(KittiEvaluationError, match="res: results folder not found"):
        evaluate_kitti_folder(root, out)
    out.mkdir()
    with pytest.raises(KittiEvaluationError, match="res/0001.txt: no results for sequence 0001"):
        evaluate_kitti_folder(root, out)
    (out / "0001.txt").write_text("0 1 Car -1 -1 -10 1 2 3\n")
    with pytest.raises(KittiError, match="res/0001.txt:1: results row has 9 columns"):
        evaluate_kitti_folder(root, out)


def test_folder_scoring_and_tables(tmp_path: Path) -> None:
    root = write_tiny_kitti(tmp_path)
    write_kitti_results(tmp_path / "res" / "0001.txt", tracks(car_track([3, 3, 4, 4])))
    report = evaluate_kitti_folder(root, tmp_path / "res", sequences=["0001"])
    assert report.classes["car"].sequences["0001"]["IDS"] == 1
    assert report.classes["car"].gt_tracks == {"0001": 1} and report.classes["car"].gt_boxes == {"0001": 4}
    table = report.table()
    assert table.splitlines()[0] == "car" and "pedestrian" in table.splitlines()
    assert "COMBINED" in table and "HOTA" in table and "IDS" in table
    js = report.to_json()
    assert js["classes"]["car"]["combined"]["MOTA"] == pytest.approx(75.0)


# ---- on the shared KITTI data -------------------------------------------------------------------------------

def gt_as_tracks(labels: KittiLabels) -> KittiTracks:
    """The Car and Pedestrian ground truth rows as results (the track id as id, score 1)."""
    gt = labels.select(np.isin(labels.types, ["Car", "Pedestrian"]))
    return KittiTracks(gt.frames, gt.track_ids, np.char.lower(gt.types).astype("<U10"), gt.boxes, np.ones(len(gt)))


def test_ground_truth_as_results_scores_100(kitti: Path) -> None:
    seqs = find_kitti_sequences(kitti, with_detections=False)
    report = evaluate_kitti({s.name: (s.label_file, s.num_frames) for s in seqs},
                            {s.name: gt_as_tracks(s.labels) for s in seqs})
    for cls, scores in report.classes.items():
        c = scores.combined
        assert (c["HOTA"], c["DetA"], c["AssA"], c["MOTA"], c["IDF1"]) == pytest.approx((100.0,) * 5), cls
        assert (c["FP"], c["FN"], c["IDS"]) == (0, 0, 0), cls
        for name, m in scores.sequences.items():
            if scores.gt_boxes[name]:
                assert m["HOTA"] == pytest.approx(100.0), (cls, name)
    # the ground truth that counts after the distractor rules (truncated > 0, occluded > 2 and Van left out)
    assert sum(report.classes["car"].gt_tracks.values()) == 379
    assert sum(report.classes["pedestrian"].gt_tracks.values()) == 25


def test_one_id_changed_halfway_is_one_switch(kitti: Path) -> None:
    (seq,) = find_kitti_sequences(kitti, ["0000"], with_detections=False)
    res = gt_as_tracks(seq.labels)
    # the car track with the most boxes that count (truncated 0, occluded <= 2); its id changes from the
    # middle one of those on
    lab = seq.labels
    counted = (lab.types == "Car") & (lab.truncated == 0) & (lab.occluded <= 2)
    ids, n = np.unique(lab.track_ids[counted], return_counts=True)
    tid = int(ids[np.argmax(n)])
    mid = int(np.median(lab.frames[counted & (lab.track_ids == tid)]))
    ids_out = res.ids.copy()
    ids_out[(res.ids == tid) & (res.frames >= mid)] = res.ids.max() + 1000
    res = KittiTracks(res.frames, ids_out, res.classes, res.boxes, res.scores)
    report = evaluate_kitti({"0000": (seq.label_file, seq.num_frames)}, {"0000": res})
    car, ped = report.classes["car"].combined, report.classes["pedestrian"].combined
    assert (car["IDS"], car["FP"], car["FN"]) == (1, 0, 0)
    assert car["MOTA"] < 100.0 and car["IDF1"] < 100.0 and car["AssA"] < 100.0 and car["DetA"] == pytest.approx(100)
    assert ped["HOTA"] == pytest.approx(100.0) and ped["IDS"] == 0


def test_detections_only_ceiling(kitti: Path) -> None:
    """Every PointRCNN detection (all scores) its own track of one box: no tracking, so AssA is near zero and
    DetA is what the detections alone reach. Figures reported in docs/kitti.md."""
    seqs = find_kitti_sequences(kitti)
    res = {}
    for s in seqs:
        frames = np.concatenate([np.full(len(d), f, np.int64) for f, d in enumerate(s.detections)])
        res[s.name] = KittiTracks(frames, np.arange(len(frames), dtype=np.int64),
                                  np.concatenate([d.classes for d in s.detections]),
                                  np.concatenate([d.boxes for d in s.detections]),
                                  np.concatenate([d.scores for d in s.detections]))
    report = evaluate_kitti({s.name: (s.label_file, s.num_frames) for s in seqs}, res)
    car, ped = report.classes["car"].combined, report.classes["pedestrian"].combined
    print("\n" + report.table())
    assert (round(car["HOTA"], 1), round(car["DetA"], 1), round(car["AssA"], 1)) == (11.7, 58.6, 2.5)
    assert (round(ped["HOTA"], 1), round(ped["DetA"], 1), round(ped["AssA"], 1)) == (3.8, 10.4, 1.9)
    assert (car["FP"], car["FN"], car["IDS"]) == (4989, 1723, 13596)
