"""The calibration benchmark's metric functions on tiny hand cases, and its KITTI reading on a tiny folder."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from benchmarks.kitti_calibration import (
    LEVELS,
    METHODS,
    Samples,
    band_index,
    band_names,
    goal_row,
    kitti_samples,
    main,
    match,
    position_errors,
    precision_recall,
    states,
    summarise,
    to_base,
    track_stats,
)
from stmot_ros.core.calibration import EgoPose
from stmot_ros.core.config import preset
from test.kitti.conftest import kitti_root, write_tiny_kitti


def test_bands() -> None:
    assert band_names() == ["0-10", "10-20", "20-40", "40+"]
    d = np.array([0.0, 9.99, 10.0, 19.9, 20.0, 39.9, 40.0, 500.0])
    assert band_index(d).tolist() == [0, 0, 1, 1, 2, 2, 3, 3]


def test_position_errors() -> None:
    # ahead at 10 m, estimated 1 m too far and 1 m left: d_est = hypot(11, 1), lateral +1 (left positive);
    # to the left at 10 m, estimated 0.5 m forward (to the right of that line of sight) and 2 m too far
    true = np.array([[10.0, 0.0], [0.0, 10.0], [5.0, 5.0]])
    est = np.array([[11.0, 1.0], [0.5, 12.0], [math.nan, math.nan]])
    d_true, d_est, lateral = position_errors(est, true)
    assert d_true == pytest.approx([10.0, 10.0, math.hypot(5, 5)])
    assert d_est[:2] == pytest.approx([math.hypot(11, 1), math.hypot(0.5, 12)]) and np.isinf(d_est[2])
    assert lateral[:2] == pytest.approx([1.0, -0.5]) and np.isinf(lateral[2])


def test_summarise_medians_and_no_ground() -> None:
    # errors 1, 2, inf m; relative 0.1, 0.1, inf; |lateral| 0.1, 0.3, inf
    s = summarise(np.array([10.0, 20.0, 40.0]), np.array([11.0, 18.0, math.inf]), np.array([0.1, -0.3, math.inf]))
    assert (s.n, s.abs_m, s.rel, s.lateral_m, s.no_ground) == pytest.approx((3, 2.0, 0.1, 0.3, 1 / 3))
    assert summarise(np.zeros(0), np.zeros(0), np.zeros(0)).n == 0


def test_precision_recall() -> None:
    d_true = np.array([5.0, 15.0, 25.0, 35.0])
    d_est = np.array([6.0, 22.0, 18.0, 40.0])
    # at 20 m: predicted inside {5, 25}, truly inside {5, 15}: one of two right, one of two found
    assert precision_recall(d_est, d_true, 20.0) == pytest.approx((0.5, 0.5))
    assert precision_recall(d_est, d_true, 30.0) == pytest.approx((1.0, 1.0))
    # the boundary is inside (d <= R); an infinite estimate is outside
    assert precision_recall(np.array([20.0, math.inf]), np.array([20.0, 10.0]), 20.0) == pytest.approx((1.0, 0.5))
    p, r = precision_recall(d_est, d_true, 1.0)
    assert math.isnan(p) and math.isnan(r)


def test_track_stats() -> None:
    keys = np.array(["b", "a", "a", "a", "a"])
    err = np.array([[0.0, 0.5], [1.0, 0.0], [3.0, 0.0], [2.0, 0.0], [math.nan, 0.0]])
    n, med, jitter, step = track_stats(keys, err)
    # a: errors 1, 3, 2 m along x (the NaN row left out): median 2, std sqrt(2/3), steps 2 and 1 m: RMS
    # sqrt(5/2); b: one frame, no jitter and no step
    assert n.tolist() == [3, 1]
    assert med == pytest.approx([2.0, 0.5])
    assert jitter == pytest.approx([math.sqrt(2 / 3), 0.0])
    assert step[0] == pytest.approx(math.sqrt(2.5)) and math.isnan(step[1])


def test_states_precedence() -> None:
    cut = np.array([True, False, False, False, True])
    truncated = np.array([True, True, False, False, False])
    occluded = np.array([True, True, True, False, False])
    assert states(cut, truncated, occluded).tolist() == ["cut at bottom", "truncated", "occluded", "clean",
                                                         "cut at bottom"]


def test_match_and_to_base() -> None:
    a = np.array([[0.0, 0.0, 10.0, 10.0], [100.0, 0.0, 10.0, 10.0]])
    b = np.array([[101.0, 0.0, 10.0, 10.0], [0.0, 0.0, 10.0, 20.0], [50.0, 0.0, 10.0, 10.0]])
    assert sorted(match(a, b)) == [(0, 1), (1, 0)]  # IoU 0.5 and 0.82; the box at 50 overlaps nothing
    assert match(a, b, min_iou=0.6) == [(1, 0)]
    # the vehicle at (1, 2) heading +y: odom (1.8, 10) is 8 m ahead and 0.8 m right
    assert to_base(np.array([[1.8, 10.0]]), EgoPose(0.0, 1.0, 2.0, math.pi / 2))[0] == pytest.approx([8.0, -0.8])


def test_goal_row_counts_clean_cars_within_40_m() -> None:
    true = np.array([[10.0, 0.0], [30.0, 0.0], [50.0, 0.0], [10.0, 0.0]])
    est = np.array([[11.0, 0.0], [33.0, 0.0], [50.0, 0.0], [20.0, 0.0]])
    s = Samples(np.array(["car", "car", "car", "pedestrian"]), np.full(4, "clean"), true, {"foot": est},
                np.full(4, ""), np.full(4, "0000"))
    g = goal_row(s, "foot")
    assert g["clean cars < 40 m"] == 2 and g["median rel"] == pytest.approx(0.1)
    assert (g["P@30"], g["R@30"]) == pytest.approx((1.0, 2 / 3))  # 33 m is out: of 10, 30, 10 inside two found


def test_kitti_truth_in_camera_2_and_base_axes(tmp_path: Path) -> None:
    # the tiny folder's car is at x = 1.0, z = 20.0 of the reference camera; camera 2 sees it shifted by
    # inv(K) @ P2[:, 3]: tz = 0.002745884, tx = (44.85728 - 609.5593 tz) / 721.5377 = 0.0599 m, so in
    # base_link (x = z, y = -x) it is at (20.0027, -1.0599)
    root = write_tiny_kitti(tmp_path / "kitti")
    out, sizes = kitti_samples(root, None, preset("default"), LEVELS, lambda _m: None)
    lab = out["label"]
    assert len(lab.cls) == 4 and set(lab.cls.tolist()) == {"car"} and set(lab.seq.tolist()) == {"0001"}
    tz = 0.002745884
    assert lab.true[0] == pytest.approx([20.0 + tz, -(1.0 + (44.85728 - 609.5593 * tz) / 721.5377)])
    assert set(out) >= {"label", "detection"}
    assert len(out["detection"].cls) == 1  # frame 0's car detection is its label's box
    assert out["detection"].est["foot"].shape == (1, 2) and set(out["detection"].est) == set(METHODS)
    assert sizes["car"] == {"n": 4, "height": 1.5, "length": 3.9, "width": 1.6}


def test_missing_kitti_folder_is_one_line_and_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--kitti", str(tmp_path / "nowhere"), "--no-synth"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "nowhere" in err[0]


def test_size_prior_meets_the_goal_on_shared_kitti_labels() -> None:
    """The shared sequences, the calibration alone (ground-truth boxes): the size prior places clean cars within
    40 m to a median below 10 % and decides 30 m with P and R of at least 0.9, where eqs. 2-3 do not."""
    root = kitti_root()
    if root is None:
        pytest.skip("KITTI data not found: set STMOT_KITTI or place it at ../shared/kitti")
    out, _ = kitti_samples(root, None, preset("default"), ["label"], lambda _m: None)
    foot, prior = goal_row(out["label"], "foot"), goal_row(out["label"], "size prior")
    assert prior["clean cars < 40 m"] > 1000
    assert prior["median rel"] < 0.10 and prior["P@30"] >= 0.9 and prior["R@30"] >= 0.9, prior
    assert foot["median rel"] > 0.10 and foot["P@30"] < 0.9, foot
