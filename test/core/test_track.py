"""Track records: the feature model's running mean over a fixed history, the box and score views, snapshots."""
from __future__ import annotations

import numpy as np

from stmot_ros.core.track import FeatureModel, Track, TrackOutput, TrackSnapshot, TrackState


def test_feature_model_is_the_mean_of_the_last_history_vectors() -> None:
    first = np.array([1.0, 0.0])
    model = FeatureModel(first, history=2)
    np.testing.assert_array_equal(model.mean, [1.0, 0.0])
    model.add(np.array([0.0, 1.0]))
    np.testing.assert_array_equal(model.mean, [0.5, 0.5])
    model.add(np.array([0.0, 0.0]))          # the oldest ([1, 0]) drops out
    np.testing.assert_array_equal(model.mean, [0.0, 0.5])
    first[:] = 9.0                            # the model keeps copies
    model.add(np.array([0.0, 0.0]))
    np.testing.assert_array_equal(model.mean, [0.0, 0.0])


def test_track_box_is_the_kalman_centre_box_in_tlwh_and_mean_score_averages_the_hits() -> None:
    mean = np.array([50.0, 40.0, 10.0, 20.0, 1.0, 1.0, 0.0, 0.0])  # cx, cy, w, h, velocities
    track = Track(track_id=3, mean=mean, cov=np.eye(8), score=0.9, hits=4, score_sum=3.0)
    np.testing.assert_array_equal(track.box_tlwh(), [45.0, 30.0, 10.0, 20.0])
    assert track.mean_score == 0.75
    assert track.state is TrackState.TENTATIVE and not track.is_confirmed
    track.state = TrackState.CONFIRMED
    assert track.is_confirmed


def test_snapshot_is_matched_only_when_associated_this_frame_and_outputs_its_fields() -> None:
    box, xy = np.array([1.0, 2.0, 3.0, 4.0]), np.array([10.0, -2.0])
    snap = TrackSnapshot(7, box, 0.5, xy, misses=0, confirmed=True, reportable=True)
    assert snap.matched
    assert not TrackSnapshot(7, box, 0.5, None, misses=1, confirmed=True, reportable=True).matched
    out = snap.output()
    assert isinstance(out, TrackOutput) and (out.track_id, out.score) == (7, 0.5)
    assert out.box is box and out.world_xy is xy
