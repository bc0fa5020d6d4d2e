"""The peers of benchmarks/peers: ByteTrack's score fusion as the release computes it, the score maps, the
grids and labels of the registry, and norfair run through its own package (only when it is installed)."""
from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from benchmarks.peers import bytetrack, norfair_peer
from benchmarks.peers.registry import label, peers
from benchmarks.peers.scores import ACF_MAP, POINTRCNN_MAP, ScoreMap, map_frames


def test_fuse_score_multiplies_iou_by_the_detection_score_per_column() -> None:
    iou = np.array([[0.5, 0.2], [1.0, 0.0]])
    scores = np.array([0.8, 0.5])
    # by hand: 1 - IoU * score of the column's detection
    np.testing.assert_allclose(bytetrack.association_cost(iou, scores, True), [[0.6, 0.9], [0.2, 1.0]])
    np.testing.assert_allclose(bytetrack.association_cost(iou, scores, False), [[0.5, 0.8], [0.0, 1.0]])


def _two_frames(score2: float) -> list[tuple[np.ndarray, np.ndarray]]:
    # frame 2's box is moved right by 10/3 px: IoU with the (static) prediction (20/3 * 10) / (200 - 200/3) = 0.5
    return [(np.array([[0.0, 0.0, 10.0, 10.0]]), np.array([0.9])),
            (np.array([[10.0 / 3.0, 0.0, 10.0, 10.0]]), np.array([score2]))]


def test_fuse_score_decides_a_match_as_in_the_release() -> None:
    """IoU 0.5, score 0.7, match_thresh 0.6: cost 0.5 matches without fusion; fused 1 - 0.35 = 0.65 does not,
    so the track is lost and the detection starts an unconfirmed (unreported) track."""
    base = dict(track_thresh=0.6, new_track_thresh=0.7, match_thresh=0.6)
    plain = bytetrack.run(_two_frames(0.7), bytetrack.ByteParams(**base, fuse_score=False))
    fused = bytetrack.run(_two_frames(0.7), bytetrack.ByteParams(**base, fuse_score=True))
    assert [o.track_id for o in plain[1]] == [1]
    assert fused[1] == []
    assert [o.track_id for o in fused[0]] == [1] == [o.track_id for o in plain[0]]


def test_bytetrack_score_equal_to_track_thresh_is_neither_high_nor_low() -> None:
    """As the release: high is score > track_thresh, low is 0.1 < score < track_thresh; a detection at exactly
    track_thresh is used by neither association, so the track is lost in that frame."""
    frames = [(np.array([[0.0, 0.0, 10.0, 10.0]]), np.array([0.9])),
              (np.array([[0.0, 0.0, 10.0, 10.0]]), np.array([0.6]))]
    out = bytetrack.run(frames, bytetrack.ByteParams(track_thresh=0.6))
    assert out[1] == []
    frames[1] = (frames[1][0], np.array([0.59]))  # a low detection: the second association keeps the track
    assert [o.track_id for o in bytetrack.run(frames, bytetrack.ByteParams(track_thresh=0.6))[1]] == [1]


def test_bytetrack_output_filter_drops_small_and_wide_boxes_only_from_the_output() -> None:
    frames = [(np.array([[0.0, 0.0, 20.0, 10.0], [50.0, 0.0, 8.0, 10.0], [90.0, 0.0, 10.0, 20.0]]),
               np.full(3, 0.9))]
    out = bytetrack.run(frames, bytetrack.ByteParams(min_box_area=100.0, max_aspect=1.6))
    # 20x10: w/h 2 > 1.6; 8x10: area 80 <= 100; 10x20 kept
    assert [o.box.tolist() for o in out[0]] == [[90.0, 0.0, 10.0, 20.0]]


def test_linear_map_of_acf_scores() -> None:
    np.testing.assert_allclose(ACF_MAP(np.array([-0.3, 0.0, 50.0, 100.0, 127.0])), [0.0, 0.0, 0.5, 1.0, 1.0])


def test_logistic_map_of_logits_without_overflow() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # an overflow in exp would raise here
        got = POINTRCNN_MAP(np.array([0.0, math.log(3.0), -math.log(3.0), 1000.0, -1000.0]))
    np.testing.assert_allclose(got, [0.5, 0.75, 0.25, 1.0, 0.0], atol=1e-12)
    assert ScoreMap("logistic", 2.0)(np.array([2 * math.log(3.0)]))[0] == pytest.approx(0.75)


def test_score_map_rejects_unknown_kinds_and_bad_scales() -> None:
    with pytest.raises(ValueError, match="kind"):
        ScoreMap("quantile")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="scale"):
        ScoreMap("linear", 0.0)


def test_map_frames_maps_scores_and_keeps_boxes() -> None:
    boxes = np.array([[1.0, 2.0, 3.0, 4.0]])
    (b, s), = map_frames([(boxes, np.array([25.0]))], ACF_MAP)
    assert b is boxes and s.tolist() == [0.25]


def test_grids_hold_the_settings_the_originals_use() -> None:
    by_name = {p.name: p for p in peers("mot15", with_norfair=False)}
    assert list(by_name) == ["SORT", "IOU tracker", "ByteTrack"]
    sort_grid = by_name["SORT"].grid
    assert any(s["min_hits"] == 1 for s in sort_grid) and any(s["max_age"] == 5 for s in sort_grid)
    assert any(s["min_hits"] == 1 and s["max_age"] == 5 for s in sort_grid)
    byte = by_name["ByteTrack"]
    assert any(s["match_thresh"] == 0.9 and s["fuse_score"] for s in byte.grid)
    assert byte.defaults["match_thresh"] == 0.9 and byte.defaults["fuse_score"] is True
    assert byte.defaults["track_thresh"] == 0.6 and byte.defaults["track_buffer"] == 30
    for p in by_name.values():
        assert 20 <= len(p.grid) <= 25, p.name
        assert len({label(s) for s in p.grid}) == len(p.grid), p.name  # no setting twice


@pytest.mark.parametrize("dataset", ["mot15", "kitti"])
def test_every_bytetrack_setting_can_start_tracks_on_scores_in_0_1(dataset: str) -> None:
    """The release starts a track at score >= track_thresh + 0.1: with track_thresh >= 0.9 no [0, 1] score
    would ever start one, so no grid setting may go there."""
    byte = next(p for p in peers(dataset, with_norfair=False) if p.name == "ByteTrack")
    assert all(s["track_thresh"] + 0.1 < 1.0 for s in [byte.defaults, *byte.grid])
    assert len(byte.grid) == 25


def test_only_the_iou_tracker_is_labelled_offline_and_it_is_not_run_on_kitti() -> None:
    titles = [p.title for p in peers("mot15", with_norfair=False)]
    assert titles == ["SORT", "IOU tracker (offline)", "ByteTrack"]
    kitti = [p.name for p in peers("kitti", with_norfair=False)]
    assert kitti == ["SORT", "ByteTrack"]
    # KITTI's ByteTrack defaults have no pedestrian-shaped output filter, MOT15's have the release's MOT17 one
    assert "max_aspect" not in peers("kitti", with_norfair=False)[1].defaults
    assert peers("mot15", with_norfair=False)[2].defaults["max_aspect"] == 1.6


def test_label_is_compact_and_names_off_and_on() -> None:
    assert label({"score_threshold": None, "fuse_score": True, "track_thresh": 0.6, "max_age": 5}) == \
        "score>=off fuse=on high=0.6 age=5"
    assert label({}) == "defaults"


def test_registry_runs_every_peer_on_a_tiny_sequence() -> None:
    frames = [(np.array([[10.0 + 3 * t, 10, 20, 40], [200.0 - 3 * t, 12, 20, 40]]), np.array([0.9, 0.8]))
              for t in range(10)]
    for p in peers("mot15", with_norfair=False):
        out = p.run(frames, p.defaults, 30.0)
        assert len(out) == 10, p.name
        assert {o.track_id for o in out[-1]} == {1, 2}, p.name


def test_norfair_points_round_trip() -> None:
    box = np.array([10.0, 20.0, 30.0, 40.0])
    np.testing.assert_allclose(norfair_peer.to_norfair_points(box), [[10.0, 20.0], [40.0, 60.0]])
    np.testing.assert_allclose(norfair_peer.from_norfair_points(norfair_peer.to_norfair_points(box)), box)


def test_norfair_peer_tracks_two_boxes_with_its_own_code() -> None:
    pytest.importorskip("norfair", reason="norfair (a benchmark dependency) is not installed")
    frames = [(np.array([[10.0 + 3 * t, 10, 20, 40], [200.0 - 3 * t, 12, 20, 40]]), np.array([0.9, 0.8]))
              for t in range(12)]
    out = norfair_peer.run(frames)
    # initialization_delay = hit_counter_max // 2 = 4: the 5th hit (frame index 4) is the first reported
    assert all(f == [] for f in out[:4])
    last = {o.track_id: o for o in out[-1]}
    assert len(last) == 2
    xs = sorted(float(o.box[0]) for o in last.values())
    assert xs == pytest.approx([43.0, 167.0], abs=2.0)  # near the last detections' x (43 and 167)
    assert sorted(round(o.score, 6) for o in last.values()) == [0.8, 0.9]
    assert "norfair" in [p.name for p in peers("kitti")]


def test_norfair_min_score_keeps_low_score_detections_away_from_norfair() -> None:
    """norfair's detection_threshold alone lets a low-score detection create an object; min_score does not."""
    pytest.importorskip("norfair", reason="norfair (a benchmark dependency) is not installed")
    frames = [(np.array([[10.0 + 3 * t, 10, 20, 40], [200.0 - 3 * t, 12, 20, 40]]), np.array([0.9, 0.2]))
              for t in range(8)]
    only_threshold = norfair_peer.run(frames, norfair_peer.NorfairParams(detection_threshold=0.5))
    filtered = norfair_peer.run(frames, norfair_peer.NorfairParams(detection_threshold=0.5, min_score=0.5))
    assert len(only_threshold[-1]) == 2
    assert len(filtered[-1]) == 1 and filtered[-1][0].box[0] < 100.0
