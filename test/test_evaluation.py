"""Tests of stmot_ros.evaluation: tiny hand-computed cases, a motmetrics cross-check and MOT15 gt vs itself."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from stmot_ros.errors import EvaluationError
from stmot_ros.evaluation import (HOTA_PARTS, METRICS, box_iou, evaluate, evaluate_sequence, load_results,
                                  score_sequence)


def rows(*entries: tuple[float, ...], last: float = 1.0) -> np.ndarray:
    """(frame, id, x, y, w, h) tuples -> MOT rows with flag/score column ``last`` and 3 trailing -1 columns."""
    return np.array([[*e, last, -1, -1, -1] for e in entries], dtype=float).reshape(-1, 10)


def track(tid: int, frames: range, x: float, y: float = 0.0, w: float = 10.0, h: float = 20.0) -> list[tuple]:
    """A static box (x, y, w, h) with id ``tid`` over ``frames``."""
    return [(f, tid, x, y, w, h) for f in frames]


# Sequence A (4 frames): gt objects 1 and 2; track 20 follows object 2 for frames 1-3 only and is misplaced in
# frame 4 -> one FP and one FN, no IDS.  GT = 8.
GT_A = rows(*track(1, range(1, 5), 0), *track(2, range(1, 5), 100))
RES_A = rows(*track(10, range(1, 5), 0), *track(20, range(1, 4), 100), (4, 20, 300, 0, 10, 20))
# Sequence B (6 frames): one gt object, tracker id 1 for frames 1-4 then id 2 for frames 5-6 -> one IDS.
GT_B = rows(*track(7, range(1, 7), 50))
RES_B = rows(*track(1, range(1, 5), 50), *track(2, range(5, 7), 50))


def test_perfect_tracking_scores_100() -> None:
    gt = rows(*track(1, range(1, 4), 0), *track(2, range(1, 4), 100))
    m = evaluate_sequence(gt, gt.copy(), 3)
    assert set(m) == set(METRICS) | set(HOTA_PARTS)
    for k in ("HOTA", "MOTA", "MOTP", "IDF1"):
        assert m[k] == pytest.approx(100.0)
    assert (m["FP"], m["FN"], m["IDS"], m["Frag"], m["MT"], m["ML"]) == (0, 0, 0, 0, 2, 0)


def test_one_fp_one_fn() -> None:
    m = evaluate_sequence(GT_A, RES_A, 4)
    assert (m["FP"], m["FN"], m["IDS"]) == (1, 1, 0)
    assert m["MOTA"] == pytest.approx(100 * (1 - (1 + 1 + 0) / 8))
    # IDTP = 7, IDFP = 1, IDFN = 1
    assert m["IDF1"] == pytest.approx(100 * 2 * 7 / (2 * 7 + 1 + 1))
    assert m["MOTP"] == pytest.approx(100.0)
    # object 2 is tracked 3/4 = 75% of its life: partly tracked, not MT (> 80%)
    assert (m["MT"], m["ML"], m["Frag"]) == (1, 0, 0)


def test_identity_switch() -> None:
    m = evaluate_sequence(GT_B, RES_B, 6)
    assert (m["FP"], m["FN"], m["IDS"], m["Frag"]) == (0, 0, 1, 0)
    assert m["MOTA"] == pytest.approx(100 * (1 - 1 / 6))
    # best id assignment 7 <-> 1: IDTP = 4, IDFN = 2 (frames 5-6), IDFP = 2 (track 2)
    assert m["IDF1"] == pytest.approx(100 * 2 * 4 / (2 * 4 + 2 + 2))
    # DetA = 1 at every alpha; AssA = (4 * 4/6 + 2 * 2/6) / 6 = 5/9
    assert m["HOTA"] == pytest.approx(100 * math.sqrt(5 / 9))


def test_motp_and_hota_from_iou() -> None:
    gt = rows((1, 1, 0, 0, 10, 10))
    res = rows((1, 5, 0, 0, 10, 7.2))  # IoU 0.72: matched at the 14 alphas 0.05..0.70 of 19
    m = evaluate_sequence(gt, res, 1)
    assert m["MOTP"] == pytest.approx(72.0)
    assert m["MOTA"] == pytest.approx(100.0)
    assert m["HOTA"] == pytest.approx(100 * 14 / 19)


def test_below_iou_threshold_is_fp_and_fn() -> None:
    gt = rows((1, 1, 0, 0, 10, 10))
    res = rows((1, 1, 0, 0, 10, 4.9))  # IoU 0.49 < 0.5
    m = evaluate_sequence(gt, res, 1)
    assert (m["FP"], m["FN"], m["IDS"]) == (1, 1, 0)
    assert m["MOTA"] == pytest.approx(-100.0)
    assert m["IDF1"] == pytest.approx(0.0)


def test_empty_results() -> None:
    for empty in (np.zeros((0, 7)), np.empty(0)):
        m = evaluate_sequence(GT_A, empty, 4)
        assert m["MOTA"] == pytest.approx(0.0)
        assert m["HOTA"] == pytest.approx(0.0)
        assert m["IDF1"] == pytest.approx(0.0)
        assert (m["FN"], m["FP"], m["IDS"], m["MT"], m["ML"]) == (8, 0, 0, 0, 2)


def test_zero_flag_gt_rows_are_dropped_without_distractor_removal() -> None:
    gt = np.vstack([rows(*track(1, range(1, 3), 0)), rows((1, 2, 100, 0, 10, 20), last=0.0)])
    res = rows(*track(1, range(1, 3), 0), (1, 9, 100, 0, 10, 20))
    s = score_sequence(gt, res, 2)
    assert s.num_gt_dets == 2 and s.num_gt_ids == 1
    assert (s.metrics["FP"], s.metrics["FN"]) == (1, 0)  # the match of the flag-0 box counts as FP (MOT15)


def test_extra_columns_ignored_and_six_columns_accepted() -> None:
    assert evaluate_sequence(GT_A, RES_A[:, :6], 4) == evaluate_sequence(GT_A, RES_A, 4)


def test_box_iou() -> None:
    a = np.array([[0, 0, 10, 10], [0, 0, 0, 5]], dtype=float)
    b = np.array([[5, 0, 10, 10], [0, 0, 10, 10]], dtype=float)
    np.testing.assert_allclose(box_iou(a, b), [[50 / 150, 1.0], [0.0, 0.0]])
    assert box_iou(a[:0], b).shape == (0, 2)


def _random_case(rng: np.random.Generator, num_frames: int) -> tuple[np.ndarray, np.ndarray]:
    """Well-separated gt objects with random lifespans; results with jitter, drops, id changes and clutter."""
    gt, res = [], []
    for obj in range(6):
        start = int(rng.integers(1, num_frames // 2))
        end = int(rng.integers(start + 5, num_frames + 1))
        x0, y0, vx = 200.0 * obj, float(rng.uniform(0, 50)), float(rng.uniform(-1, 1))
        tid, switch = 100 + obj, int(rng.integers(start, end + 1))
        for f in range(start, end + 1):
            box = (x0 + vx * (f - start), y0, 40.0, 80.0)
            gt.append((f, obj + 1, *box))
            if f == switch:
                tid += 10
            if rng.random() < 0.15:
                continue
            jitter = rng.normal(0, 4, 4) * (1.0 if rng.random() < 0.9 else 6.0)
            res.append((f, tid, *(np.array(box) + jitter)))
    for f in range(1, num_frames + 1):
        if rng.random() < 0.2:
            res.append((f, 900 + f, float(rng.uniform(0, 1200)), 300.0, 40.0, 80.0))
    return rows(*gt), rows(*res, last=0.9)


def test_agrees_with_motmetrics() -> None:
    mm = pytest.importorskip("motmetrics")
    rng = np.random.default_rng(12345)
    num_frames = 40
    gt, res = _random_case(rng, num_frames)
    acc = mm.MOTAccumulator(auto_id=True)
    for f in range(1, num_frames + 1):
        g, r = gt[gt[:, 0] == f], res[res[:, 0] == f]
        dist = 1.0 - box_iou(g[:, 2:6], r[:, 2:6])  # motmetrics' iou_matrix uses np.asfarray (gone in numpy 2)
        dist[dist > 0.5] = np.nan
        acc.update(g[:, 1].astype(int).tolist(), r[:, 1].astype(int).tolist(), dist)
    summary = mm.metrics.create().compute(
        acc, metrics=["mota", "idf1", "num_false_positives", "num_misses", "num_switches"])
    m = evaluate_sequence(gt, res, num_frames)
    assert m["IDS"] > 0 and m["FP"] > 0 and m["FN"] > 0  # the case exercises every error type
    assert m["FP"] == int(summary["num_false_positives"].iloc[0])
    assert m["FN"] == int(summary["num_misses"].iloc[0])
    assert m["IDS"] == int(summary["num_switches"].iloc[0])
    assert m["MOTA"] == pytest.approx(100 * float(summary["mota"].iloc[0]))
    assert m["IDF1"] == pytest.approx(100 * float(summary["idf1"].iloc[0]))


def test_combined_sums_counts_not_average() -> None:
    report = evaluate({"A": (GT_A, 4), "B": (GT_B, 6)}, {"A": RES_A, "B": RES_B, "unused": RES_B})
    assert list(report.sequences) == ["A", "B"]
    assert report.sequences["A"] == evaluate_sequence(GT_A, RES_A, 4)
    c = report.combined
    assert (c["FP"], c["FN"], c["IDS"], c["Frag"], c["MT"], c["ML"]) == (1, 1, 1, 0, 2, 0)
    assert c["MOTA"] == pytest.approx(100 * (1 - 3 / 14))  # GT = 8 + 6
    assert c["MOTA"] != pytest.approx((report.sequences["A"]["MOTA"] + report.sequences["B"]["MOTA"]) / 2)
    assert c["IDF1"] == pytest.approx(100 * 2 * 11 / (2 * 11 + 3 + 3))  # IDTP 7+4, IDFP 1+2, IDFN 1+2
    # HOTA (all matches at IoU 1): TP = 7 + 6, DetA = 13 / (13 + 1 + 1); AssA = mean over the 13 TPs of
    # TPA / (TPA + FNA + FPA): A has 4 TPs at 4/4 and 3 at 3/5, B has 4 at 4/6 and 2 at 2/6
    ass_a = (4 * 1 + 3 * 3 / 5 + 4 * 4 / 6 + 2 * 2 / 6) / 13
    assert c["HOTA"] == pytest.approx(100 * math.sqrt(13 / 15 * ass_a))


def test_report_json_and_table() -> None:
    report = evaluate({"A": (GT_A, 4), "B": (GT_B, 6)}, {"A": RES_A, "B": RES_B})
    js = report.to_json()
    assert set(js) == {"sequences", "combined"}
    assert set(js["sequences"]) == {"A", "B"} and set(js["combined"]) == set(METRICS) | set(HOTA_PARTS)
    assert json.loads(json.dumps(js)) == js
    lines = report.table().splitlines()
    assert lines[0].split() == ["Sequence", *METRICS]
    body = [ln for ln in lines if ln and not ln.startswith("-")]
    assert [ln.split()[0] for ln in body] == ["Sequence", "A", "B", "COMBINED"]
    assert len({len(ln) for ln in lines}) == 1  # aligned
    assert body[3].split()[2] == f"{report.combined['MOTA']:.1f}"


def test_missing_results_names_sequence() -> None:
    with pytest.raises(EvaluationError, match="TUD-Lost"):
        evaluate({"A": (GT_A, 4), "TUD-Lost": (GT_B, 6)}, {"A": RES_A})


def test_frames_beyond_sequence_name_sequence() -> None:
    with pytest.raises(EvaluationError, match="ShortSeq.*frame 6"):
        evaluate({"ShortSeq": (GT_B, 5)}, {"ShortSeq": RES_B[:4]})  # gt ends at 6 > 5
    with pytest.raises(EvaluationError, match="ShortSeq.*results.*frame 7"):
        evaluate({"ShortSeq": (GT_B, 6)}, {"ShortSeq": np.vstack([RES_B, rows((7, 1, 0, 0, 5, 5))])})
    with pytest.raises(EvaluationError, match="frame 0"):
        evaluate_sequence(GT_B, rows((0, 1, 0, 0, 5, 5)), 6)


def test_duplicate_id_in_frame_rejected() -> None:
    with pytest.raises(EvaluationError, match="id 1 more than once in frame 2"):
        evaluate_sequence(GT_B, rows((2, 1, 0, 0, 5, 5), (2, 1, 50, 0, 5, 5)), 6)


def test_load_results(tmp_path: Path) -> None:
    path = tmp_path / "B.txt"
    np.savetxt(path, RES_B, delimiter=",", fmt="%g")
    res = load_results(path, 6)
    assert res.shape == (6, 7)
    assert evaluate_sequence(GT_B, res, 6) == evaluate_sequence(GT_B, RES_B, 6)
    with pytest.raises(EvaluationError, match="B.txt"):
        load_results(path, 5)


def _load_gt(root: Path, seq: str) -> tuple[np.ndarray, int]:
    gt = np.loadtxt(root / seq / "gt" / "gt.txt", delimiter=",")
    info = (root / seq / "seqinfo.ini").read_text().splitlines()
    n = int(next(ln.split("=")[1] for ln in info if ln.startswith("seqLength")))
    return gt, n


def test_mot15_gt_against_itself_is_perfect(mot15: Path) -> None:
    gt, n = _load_gt(mot15, "TUD-Campus")
    report = evaluate({"TUD-Campus": (gt, n)}, {"TUD-Campus": gt.copy()})
    for m in (report.sequences["TUD-Campus"], report.combined):
        for k in ("HOTA", "MOTA", "MOTP", "IDF1"):
            assert m[k] == pytest.approx(100.0)
        assert (m["FP"], m["FN"], m["IDS"], m["Frag"], m["ML"]) == (0, 0, 0, 0, 0)
        assert m["MT"] == len(np.unique(gt[:, 1]))


def test_mot15_largest_sequence_against_itself_is_perfect(mot15: Path) -> None:
    """ADL-Rundle-6's ground truth scored against itself (its speed: benchmarks/timings.py)."""
    gt, n = _load_gt(mot15, "ADL-Rundle-6")
    m = evaluate_sequence(gt, gt, n)
    assert m["MOTA"] == pytest.approx(100.0) and m["IDF1"] == pytest.approx(100.0)
    assert (m["FP"], m["FN"], m["IDS"]) == (0, 0, 0)


def _sequence(root: Path) -> Path:
    from test.bags.conftest import write_sequence

    return write_sequence(root / "data", frames=6)


def test_empty_ground_truth_is_an_error(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    from stmot_ros.cli import main
    from stmot_ros.evaluation import evaluate_folders

    seq = _sequence(tmp_path)
    results = tmp_path / "results"
    results.mkdir()
    (results / "SEQ-01.txt").write_text((seq / "gt" / "gt.txt").read_text())
    gt_file = seq / "gt" / "gt.txt"
    gt_file.write_text("")  # was: COMBINED MOTA -1100 (a score against nothing)
    with pytest.raises(EvaluationError, match=f"{gt_file}: empty ground truth"):
        evaluate_folders([seq], results)
    assert main(["eval", "--gt", str(seq), "--results", str(results)]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert str(gt_file) in line and "empty ground truth" in line
    gt_file.write_text("1,1,1,2,12,22,0,-1,-1,-1\n2,1,1,2,12,22,0,-1,-1,-1\n")
    with pytest.raises(EvaluationError, match="every one of its 2 rows has flag"):
        evaluate_folders([seq], results)


def test_results_of_an_incomplete_recording_are_refused(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    from stmot_ros.bags.completeness import Incomplete, write_sidecar
    from stmot_ros.cli import main
    from stmot_ros.evaluation import evaluate_folders

    seq = _sequence(tmp_path)
    results = tmp_path / "results"
    results.mkdir()
    res = results / "SEQ-01.txt"
    res.write_text("".join(ln + "\n" for ln in (seq / "gt" / "gt.txt").read_text().splitlines()[:8]))
    write_sidecar(res, Incomplete("bags/rec", "/tracks", "the node went away", 6, 4))
    with pytest.raises(EvaluationError, match=r"incomplete recording \(the node went away\): 4 of 6 frames "
                                              r"\(2 missing\); pass --allow-incomplete"):
        evaluate_folders([seq], results)
    assert main(["eval", "--gt", str(seq), "--results", str(results)]) == 2
    capsys.readouterr()
    assert main(["eval", "--gt", str(seq), "--results", str(results), "--allow-incomplete"]) == 0
    cap = capsys.readouterr()
    assert "warning:" in cap.err and "4 of 6 frames (2 missing)" in cap.err and "SEQ-01" in cap.out


def test_a_recorded_bag_serves_as_results(tmp_path: Path) -> None:
    from stmot_ros.bags import convert_sequence
    from stmot_ros.evaluation import evaluate_folders

    seq = _sequence(tmp_path)
    results = tmp_path / "results"
    bag = convert_sequence(seq, results).bag  # results/SEQ-01/: its /ground_truth stands for /tracks here
    report = evaluate_folders([seq], results, topic="/ground_truth")
    m = report.sequences["SEQ-01"]
    assert (m["FN"], m["IDS"], m["FP"]) == (0, 0, 6) and report.warnings == []  # the flag-0 object is an FP
    meta = bag / "metadata.yaml"
    meta.write_text(meta.read_text().replace("  custom_data:\n", "  custom_data:\n    stmot.complete: 'false'\n"
                                             "    stmot.incomplete_reason: timeout\n"))
    with pytest.raises(EvaluationError, match=r"incomplete recording \(timeout\).*--allow-incomplete"):
        evaluate_folders([seq], results, topic="/ground_truth")
    report = evaluate_folders([seq], results, topic="/ground_truth", allow_incomplete=True)
    (warning,) = report.warnings
    assert "incomplete recording (timeout): 6 of 6 frames (0 missing) on /ground_truth" in warning
    with pytest.raises(EvaluationError, match="no results for sequence SEQ-01"):
        evaluate_folders([seq], tmp_path / "data")
