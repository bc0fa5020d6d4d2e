"""Eq. 1 at a track's end: the unmatched confirmed tracks matched to detections beyond the circle, by hand."""
from __future__ import annotations

import numpy as np

from stmot_ros.core.calibration import EgoPose
from stmot_ros.core.safe_exit import leaving
from stmot_ros.core.track import Track, TrackState

HERE = EgoPose(0.0, 0.0, 0.0, 0.0)
NOW = EgoPose(1.0, 0.0, 0.0, 0.0)
INSIDE_BOX = np.array([100.0, 50.0, 20.0, 40.0])
OUTSIDE_BOX = np.array([110.0, 50.0, 10.0, 20.0])


def _track(world_xy: tuple[float, float], track_id: int = 7) -> Track:
    t = Track(track_id, np.zeros(8), np.eye(8), score=42.0, state=TrackState.CONFIRMED, last_box=INSIDE_BOX)
    t.world_xy, t.world_pose, t.world_box = np.array(world_xy), HERE, INSIDE_BOX
    return t


def _leaving(tracks: list[Track], world: tuple[float, float] = (14.0, 0.0), gate: float = 5.0,
             predicted: np.ndarray = OUTSIDE_BOX, safe: float = 12.0):
    return leaving(tracks, np.arange(len(tracks)), np.array([predicted] * len(tracks)), OUTSIDE_BOX[None],
                   np.array([world]), NOW, exit_gate=gate, min_iou=0.4, safe_distance=safe)


def test_the_crossing_is_interpolated_to_the_safe_distance() -> None:
    """Last inside at 10 m (stamp 0), detected outside at 14 m (stamp 1), circle 12 m: halfway."""
    [(i, e)] = _leaving([_track((10.0, 0.0))])
    assert i == 0 and e.track_id == 7 and e.score == 42.0
    assert e.time == 0.5 and e.ended_after_s == 0.5
    assert np.allclose(e.world_xy, [12.0, 0.0]) and np.allclose(e.outside_xy, [14.0, 0.0])
    assert np.allclose(e.box, [105.0, 50.0, 15.0, 30.0])


def test_a_detection_farther_than_the_exit_gate_or_not_overlapping_is_not_the_object() -> None:
    assert _leaving([_track((10.0, 0.0))], gate=3.0) == []  # 4 m from its last position
    assert _leaving([_track((10.0, 0.0))], predicted=np.array([300.0, 50.0, 10.0, 20.0])) == []  # IoU 0


def test_a_circle_that_changed_takes_the_position_outside_at_the_frames_stamp() -> None:
    """Last inside at 13 m, but the circle is now 12 m: the two do not bracket it."""
    [(_, e)] = _leaving([_track((13.0, 0.0))])
    assert e.time == 1.0 and e.ended_after_s == 0.0 and np.allclose(e.world_xy, [14.0, 0.0])


def test_one_detection_ends_one_track() -> None:
    """Two tracks overlap the one detection outside: the Hungarian match gives it to one, here the second
    (its predicted box overlaps it more)."""
    tracks = [_track((10.0, 0.0), 1), _track((11.0, 0.0), 2)]
    predicted = np.array([[112.0, 50.0, 10.0, 20.0], OUTSIDE_BOX])
    out = leaving(tracks, np.arange(2), predicted, OUTSIDE_BOX[None], np.array([[14.0, 0.0]]), NOW,
                  exit_gate=5.0, min_iou=0.4, safe_distance=12.0)
    assert [(i, e.track_id) for i, e in out] == [(1, 2)]


def test_the_candidates_index_the_tracks() -> None:
    """Only tracks 1 and 3 are candidates (0 and 2 matched this frame, say): the exit names track 3, which is the
    one whose predicted box overlaps the detection."""
    tracks = [_track((10.0, 0.0), k) for k in range(4)]
    predicted = np.array([[300.0, 50.0, 10.0, 20.0], OUTSIDE_BOX])
    out = leaving(tracks, np.array([1, 3]), predicted, OUTSIDE_BOX[None], np.array([[14.0, 0.0]]), NOW,
                  exit_gate=5.0, min_iou=0.4, safe_distance=12.0)
    assert [(i, e.track_id) for i, e in out] == [(3, 3)]


def test_a_position_inside_of_this_frames_stamp_and_a_track_without_its_world_box() -> None:
    """Measured inside at the frame's own stamp: no time to interpolate over, the crossing is the position
    outside; without the box at that position the track's last box stands in for it."""
    t = _track((10.0, 0.0))
    t.world_pose = NOW
    [(_, e)] = _leaving([t])
    assert e.time == 1.0 and e.ended_after_s == 0.0 and np.allclose(e.world_xy, [14.0, 0.0])
    t = _track((10.0, 0.0))
    t.world_box, t.last_box = None, np.array([90.0, 50.0, 30.0, 60.0])
    [(_, e)] = _leaving([t])
    assert np.allclose(e.box, [100.0, 50.0, 20.0, 40.0])  # halfway from the last box to the outside box
