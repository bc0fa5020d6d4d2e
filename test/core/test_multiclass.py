"""One tracker per class behind the Tracker interface (no images, no calibration)."""
from __future__ import annotations

import numpy as np
import pytest

from stmot_ros.core.config import preset
from stmot_ros.core.detection import Detections
from stmot_ros.core.multiclass import MultiClassTracker, split_by_label
from stmot_ros.core.tracker import FrameInput, Tracker

CFG = preset("default").replace(min_hits=1, fast_confirm_quantile=1.0, report_score_quantile=0.0,
                                adaptive_confidence=False, spatial=False)


def _frame(boxes: list[list[float]], labels: list[str] | None) -> FrameInput:
    return FrameInput(Detections(np.array(boxes, dtype=np.float64).reshape(-1, 4), np.full(len(boxes), 10.0),
                                 None if labels is None else np.array(labels, dtype=object)))


def test_split_keeps_first_appearance_order() -> None:
    dets = _frame([[0, 0, 1, 1], [1, 0, 1, 1], [2, 0, 1, 1]], ["car", "pedestrian", "car"]).detections
    groups = split_by_label(dets)
    assert list(groups) == ["car", "pedestrian"]
    assert groups["car"].boxes[:, 0].tolist() == [0.0, 2.0] and groups["car"].labels.tolist() == ["car", "car"]
    assert list(split_by_label(dets.select(np.array([], dtype=int)))) == []
    assert list(split_by_label(Detections.empty())) == [None]


def test_unlabelled_input_gives_exactly_the_single_tracker() -> None:
    rng = np.random.default_rng(3)
    single, multi = Tracker(CFG), MultiClassTracker(CFG)
    for k in range(30):
        boxes = [[10 + 3 * k + rng.normal(), 50, 20, 40], [200 - 2 * k, 60 + rng.normal(), 22, 44]][: 1 + k % 2]
        a, b = single.step(_frame(boxes, None)), multi.step(_frame(boxes, None))
        assert [(o.track_id, o.box.tolist(), o.label) for o in a] == [(o.track_id, o.box.tolist(), o.label)
                                                                      for o in b]
        assert [s.track_id for s in single.last_snapshots] == [s.track_id for s in multi.last_snapshots]


def test_a_detection_of_another_class_never_extends_a_track() -> None:
    """A car and then, at the very same box, a pedestrian: two tracks, each keeping its class."""
    tracker = MultiClassTracker(CFG.replace(report_max_misses=0))
    first = tracker.step(_frame([[100, 100, 40, 80]], ["car"]))
    second = tracker.step(_frame([[100, 100, 40, 80]], ["pedestrian"]))
    assert [(o.track_id, o.label) for o in first] == [(1, "car")]
    assert [(o.track_id, o.label) for o in second] == [(2, "pedestrian")]  # not track 1
    assert {(s.track_id, s.label) for s in tracker.last_snapshots} == {(1, "car"), (2, "pedestrian")}
    assert tracker.classes == ["car", "pedestrian"]


def _scored_frame(boxes: list[list[float]], labels: list[str], scores: list[float]) -> FrameInput:
    return FrameInput(Detections(np.array(boxes, dtype=np.float64), np.array(scores),
                                 np.array(labels, dtype=object)))


def test_cross_class_suppression_keeps_one_object_of_two_classes() -> None:
    """A cyclist reported as a pedestrian too (IoU 0.82), the pedestrian first in the array: with class_nms_iou
    0.5 only the higher-scoring cyclist is tracked; off (1), both; a pedestrian far from it always stays; the
    suppression's time counts in the clean stage."""
    boxes = [[104, 100, 40, 80], [100, 100, 40, 80], [400, 100, 40, 80]]
    labels = ["pedestrian", "cyclist", "pedestrian"]
    for iou, reported in [(0.5, [("cyclist", 100.0), ("pedestrian", 400.0)]),
                          (1.0, [("cyclist", 100.0), ("pedestrian", 104.0), ("pedestrian", 400.0)])]:
        tracker = MultiClassTracker(CFG.replace(class_nms_iou=iou))
        for _ in range(3):
            out = tracker.step(_scored_frame(boxes, labels, [5.0, 6.0, 5.0]))
        assert sorted((str(o.label), float(o.box[0])) for o in out) == reported
        assert tracker.stage_seconds["clean"] > 0


@pytest.mark.parametrize("cyclists", [{"min_confidence": 7.0}, {"min_box_height": 100.0}])
def test_a_detection_its_class_drops_suppresses_nothing(cyclists: dict[str, float]) -> None:
    """The cyclist scores above the pedestrian but is below the cyclists' own min_confidence or min_box_height:
    it is dropped by its class, so it must not take the pedestrian with it."""
    cfg = CFG.replace(class_nms_iou=0.5, class_overrides={"cyclist": cyclists})
    tracker = MultiClassTracker(cfg)
    for _ in range(3):
        out = tracker.step(_scored_frame([[100, 100, 40, 80], [104, 100, 40, 80]], ["cyclist", "pedestrian"],
                                         [6.0, 5.0]))
    assert [str(o.label) for o in out] == ["pedestrian"]


def test_each_class_uses_its_overrides_and_ids_stay_unique() -> None:
    cfg = CFG.replace(class_overrides={"pedestrian": {"min_hits": 3, "fast_confirm_hits": 3}})
    tracker = MultiClassTracker(cfg)
    seen: dict[int, str] = {}
    for k in range(4):
        out = tracker.step(_frame([[10 + k, 10, 20, 40], [300 + k, 10, 20, 40]], ["car", "pedestrian"]))
        for o in out:
            assert seen.setdefault(o.track_id, o.label) == o.label
        reported = sorted(str(o.label) for o in out)
        assert reported == (["car"] if k < 2 else ["car", "pedestrian"])  # the pedestrian needs 3 hits
    assert len(seen) == 2


def test_tracks_age_in_frames_without_their_class_and_reset_forgets_all() -> None:
    cfg = CFG.replace(max_age=1, report_max_misses=0)
    tracker = MultiClassTracker(cfg)
    tracker.step(_frame([[10, 10, 20, 40], [300, 10, 20, 40]], ["car", "pedestrian"]))
    for _ in range(3):  # only cars from now on: the pedestrian's track is removed after max_age misses
        tracker.step(_frame([[10, 10, 20, 40]], ["car"]))
    assert [s.label for s in tracker.last_snapshots] == ["car"]
    assert sum(tracker.stage_seconds.values()) > 0
    tracker.reset()
    assert tracker.classes == [] and tracker.last_snapshots == []
    assert [o.track_id for o in tracker.step(_frame([[10, 10, 20, 40]], ["car"]))] == [1]


def test_a_reconfigure_that_resets_a_class_never_reuses_an_id() -> None:
    tracker = MultiClassTracker(CFG)
    assert [o.track_id for o in tracker.step(_frame([[100, 10, 20, 40]], ["car"]))] == [1]
    tracker.reconfigure(CFG.replace(class_overrides={"car": {"score_window": 501}}))  # a layout change: reset
    assert [o.track_id for o in tracker.step(_frame([[600, 10, 20, 40]], ["car"]))] == [2]


@pytest.mark.parametrize("calibrated", [False, True])
def test_the_camera_motion_is_estimated_once_per_frame_for_every_class(calibrated: bool, monkeypatch) -> None:
    """Two classes on an image: one estimate per frame, masked by both classes' boxes, and each class's tracker
    is given it instead of estimating its own; with a camera model and a moving ego pose only the first frame
    (whose motion the odometry does not give yet) is looked at."""
    from stmot_ros.core import camera_motion
    from stmot_ros.core.calibration import CameraModel, EgoPose
    calls: list[int] = []
    real = camera_motion.ImageMotion.estimate

    def counted(self, image, boxes):
        calls.append(len(boxes))
        return real(self, image, boxes)

    monkeypatch.setattr(camera_motion.ImageMotion, "estimate", counted)
    mct = MultiClassTracker(preset("default").replace(adaptive_confidence=False))
    image = np.random.default_rng(0).integers(0, 255, (120, 160, 3), dtype=np.uint8)
    camera = CameraModel(fx=100.0, fy=100.0, cx=80.0, cy=60.0, width=160, height=120, mount_height=1.5,
                         pitch=0.0) if calibrated else None
    for k in range(3):
        f = _frame([[10.0 + k, 10.0, 20.0, 40.0], [80.0, 20.0, 30.0, 20.0]], ["pedestrian", "car"])
        mct.step(FrameInput(f.detections, image, camera, EgoPose(t=float(k), x=float(k), y=0.0, yaw=0.0)
                            if calibrated else None))
    assert calls == ([2] if calibrated else [2, 2, 2])
