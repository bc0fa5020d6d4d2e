"""Tracker behaviour on generated scenes: identities through a crossing, re-association after a gap."""
from __future__ import annotations

from typing import Any, Callable

import numpy as np
import pytest

from stmot_ros.core.config import preset
from stmot_ros.core.detection import Detections, iou_matrix
from stmot_ros.core.multiclass import MultiClassTracker
from stmot_ros.core.tracker import FrameInput, Tracker, report_misses

H, W = 240, 480
BOX_W, BOX_H = 30.0, 80.0


def _textured(colour: tuple[int, int, int], rng: np.random.Generator) -> np.ndarray:
    patch = np.empty((int(BOX_H), int(BOX_W), 3), dtype=np.float64)
    patch[:] = colour
    patch += rng.normal(0, 12, patch.shape)
    return np.clip(patch, 0, 255).astype(np.uint8)


def _scene(frames: int, seed: int = 0, speed: float = 5.0) -> list[tuple[np.ndarray, np.ndarray]]:
    """Two objects crossing: red moves right, blue moves left, blue drawn in front; returns (image, boxes)."""
    rng = np.random.default_rng(seed)
    background = rng.integers(90, 140, size=(H, W, 3)).astype(np.uint8)
    red, blue = _textured((40, 40, 200), rng), _textured((200, 60, 30), rng)
    out = []
    for k in range(frames):
        xr, xb = 60.0 + speed * k, 380.0 - speed * k
        img = background.copy()
        boxes = np.array([[xr, 80.0, BOX_W, BOX_H], [xb, 90.0, BOX_W, BOX_H]])
        for (x, y, _, _), patch in zip(boxes, (red, blue)):
            xi, yi = int(round(x)), int(round(y))
            img[yi:yi + int(BOX_H), xi:xi + int(BOX_W)] = patch
        out.append((img, boxes))
    return out


def _ids_per_object(tracker: Tracker, scene, drop=lambda k, i: False) -> list[list[int | None]]:
    """For each frame, the track id reported nearest to each ground-truth object (None: not reported)."""
    ids = []
    for k, (img, boxes) in enumerate(scene):
        keep = np.array([not drop(k, i) for i in range(len(boxes))])
        dets = Detections(boxes[keep], np.full(int(keep.sum()), 50.0))
        outs = tracker.step(FrameInput(dets, img))
        row: list[int | None] = []
        for b in boxes:
            best = min(outs, key=lambda o: np.abs(o.box - b).sum(), default=None)
            row.append(best.track_id if best is not None and np.abs(best.box - b).sum() < 20 else None)
        ids.append(row)
    return ids


@pytest.mark.parametrize("features", [True, False])
def test_two_crossing_objects_keep_their_identities(features: bool) -> None:
    cfg = preset("default").replace(spatial=features, temporal=features, adaptive_confidence=False)
    scene = _scene(64)
    ids = _ids_per_object(Tracker(cfg), scene)
    before, after = ids[cfg.min_hits + 1], ids[-1]
    assert None not in before and None not in after
    assert before[0] != before[1]
    assert after == before, f"identities swapped or lost: {before} -> {after}"


@pytest.mark.parametrize("report_max_misses", [0, 2])
def test_hidden_target_comes_back_with_its_id(report_max_misses: int) -> None:
    """Hidden for 7 frames (< max_age): reported with its predicted box through ``report_max_misses`` missed
    frames, then not at all until its detections come back, with the same id."""
    cfg = preset("default").replace(adaptive_confidence=False, report_max_misses=report_max_misses,
                                    report_max_misses_still=report_max_misses, report_misses_per_hit=0.0)
    scene = [(img, boxes[:1]) for img, boxes in _scene(40)]
    gap = range(15, 15 + cfg.max_age // 2)
    ids = _ids_per_object(Tracker(cfg), scene, drop=lambda k, i: k in gap)
    tid = ids[14][0]
    assert tid is not None
    assert [ids[k][0] for k in gap] == [tid] * report_max_misses + [None] * (len(gap) - report_max_misses)
    assert ids[gap.stop + 2][0] == tid


def test_target_hidden_longer_than_max_age_gets_a_new_id() -> None:
    cfg = preset("default").replace(adaptive_confidence=False, max_age=3)
    scene = [(img, boxes[:1]) for img, boxes in _scene(40)]
    ids = _ids_per_object(Tracker(cfg), scene, drop=lambda k, i: 15 <= k < 22)
    assert ids[14][0] is not None and ids[30][0] is not None
    assert ids[30][0] != ids[14][0]


def test_memory_stays_flat_over_a_long_stream() -> None:
    """Objects come and go for 600 frames: live tracks and ILDA classes stay bounded by the scene."""
    cfg = preset("default").replace(adaptive_confidence=False, temporal=False)
    tracker = Tracker(cfg)
    rng = np.random.default_rng(3)
    img = rng.integers(0, 255, size=(H, W, 3)).astype(np.uint8)
    counts = []
    for k in range(600):
        phase = k % 60  # an object lives 40 frames, then vanishes; a new one appears each cycle
        boxes = np.array([[20.0 + 5 * phase, 50.0, 30.0, 60.0]]) if phase < 40 else np.zeros((0, 4))
        tracker.step(FrameInput(Detections(boxes, np.full(len(boxes), 10.0)), img))
        counts.append((len(tracker.tracks), len(tracker._ilda.classes)))
    assert max(c[0] for c in counts) <= 2
    assert max(c[1] for c in counts) <= 2


def test_empty_and_invalid_detections_are_harmless() -> None:
    tracker = Tracker(preset("default"))
    assert tracker.step(FrameInput(Detections.empty())) == []
    bad = Detections(np.array([[np.nan, 0, 10, 10], [0, 0, -5, 10], [0, 0, 10, 0]]), np.array([1.0, 1, 1]))
    assert tracker.step(FrameInput(bad)) == []
    assert tracker.tracks == []


def test_calibration_eliminates_detections_beyond_safe_distance() -> None:
    from stmot_ros.core.calibration import CameraModel, EgoPose
    cam = CameraModel.from_fov(640, 480, 90.0, mount_height=1.5, pitch=0.0)
    pose = EgoPose(0.0, 0.0, 0.0, 0.0)
    cfg = preset("default").replace(adaptive_confidence=False, min_hits=1, safe_distance=20.0)
    # level camera: a foot point v rows below the centre is at distance fx * h / v
    near_v, far_v = 240 + 320 * 1.5 / 10.0, 240 + 320 * 1.5 / 40.0   # 10 m and 40 m
    boxes = np.array([[300.0, near_v - 100, 40, 100], [100.0, far_v - 30, 12, 30]])
    outs = Tracker(cfg).step(FrameInput(Detections(boxes, np.array([5.0, 5.0])), camera=cam, ego_pose=pose))
    assert len(outs) == 1 and outs[0].world_xy is not None
    assert np.isclose(np.hypot(*outs[0].world_xy), np.hypot(10.0, (320 - 320) / 320 * 10.0), rtol=0.05)


def test_reconfigure_keeps_tracks_unless_the_layout_changes() -> None:
    cfg = preset("default").replace(adaptive_confidence=False)
    tracker = Tracker(cfg)
    scene = [(img, boxes[:1]) for img, boxes in _scene(10)]
    _ids_per_object(tracker, scene)
    assert tracker.tracks
    tracker.reconfigure(cfg.replace(match_threshold=0.2, max_age=40))
    assert tracker.tracks and tracker.config.max_age == 40
    tracker.reconfigure(tracker.config.replace(hist_stripes=1))
    assert tracker.tracks == []


def test_ego_motion_compensation_shifts_predictions_by_fx_dpsi() -> None:
    """A static object seen while the vehicle turns left: its image column moves right by fx * dpsi per
    frame; with compensation the prediction lands on it, without it the track falls behind and is lost."""
    from stmot_ros.core.calibration import CameraModel, EgoPose
    cam = CameraModel.from_fov(640, 480, 90.0, mount_height=1.5, pitch=0.0)   # fx = 320
    dpsi = 0.06                                                                 # 3.4 deg per frame: 19 px
    ids = {}
    for compensate in (True, False):
        cfg = preset("default").replace(adaptive_confidence=False, spatial=False, ego_motion_compensation=compensate, ego_motion_translation=False,
                                        min_hits=1, fast_confirm_quantile=1.0, report_score_quantile=0.0)
        tracker = Tracker(cfg)
        seen = []
        for k in range(12):
            box = np.array([[100.0 + cam.fx * dpsi * k, 300.0, 20.0, 40.0]])
            outs = tracker.step(FrameInput(Detections(box, np.array([1.0])), camera=cam,
                                           ego_pose=EgoPose(0.1 * k, 0.0, 0.0, dpsi * k)))
            seen.append(outs[0].track_id if outs else None)
        ids[compensate] = seen
    assert len(set(ids[True])) == 1, ids[True]
    assert len(set(i for i in ids[False] if i is not None)) > 1, ids[False]


def test_track_leaving_the_safe_distance_ends_at_the_interpolated_crossing() -> None:
    """An object receding 2 m per frame along the axis: 49 m at frame 2, 51 m at frame 3. Its track ends at
    frame 3, and the crossing of the 50 m circle is interpolated halfway between the two frames."""
    from stmot_ros.core.calibration import CameraModel, EgoPose
    cam = CameraModel.from_fov(640, 480, 90.0, mount_height=1.5, pitch=0.0)   # fx = 320, horizon row 240
    cfg = preset("default").replace(adaptive_confidence=False, spatial=False, min_hits=1, safe_distance=50.0,
                                    fast_confirm_quantile=1.0, report_score_quantile=0.0)
    tracker = Tracker(cfg)
    reported, exits = [], []
    for k in range(6):
        d = 45.0 + 2.0 * k
        foot, height = 240.0 + cam.fx * 1.5 / d, cam.fx * 1.75 / d
        box = np.array([[320.0 - height / 5, foot - height, height / 2.5, height]])
        outs = tracker.step(FrameInput(Detections(box, np.array([1.0])), camera=cam,
                                       ego_pose=EgoPose(0.1 * k, 0.0, 0.0, 0.0)))
        reported.append([o.track_id for o in outs])
        exits.extend(tracker.exits)
    assert reported[:3] == [[1], [1], [1]] and reported[3:] == [[], [], []]
    assert len(exits) == 1 and exits[0].track_id == 1
    assert abs(exits[0].time - 0.25) < 0.01
    assert tracker.tracks == []


def _road(safe_distance: float) -> tuple[Any, Tracker, Callable[[float], np.ndarray]]:
    """A 90-degree camera 1.5 m above a flat road (fx 320, horizon row 240), a one-hit tracker with that safe
    distance, and the tlwh box of a 1.75 m object standing ``d`` m ahead."""
    from stmot_ros.core.calibration import CameraModel
    cam = CameraModel.from_fov(640, 480, 90.0, mount_height=1.5, pitch=0.0)
    cfg = preset("default").replace(adaptive_confidence=False, spatial=False, min_hits=1,
                                    safe_distance=safe_distance, fast_confirm_quantile=1.0, report_score_quantile=0.0)

    def box(d: float) -> np.ndarray:
        foot, height = 240.0 + cam.fx * 1.5 / d, cam.fx * 1.75 / d
        return np.array([[320.0 - height / 5, foot - height, height / 2.5, height]])
    return cam, Tracker(cfg), box


def test_the_exit_box_is_interpolated_from_the_box_of_the_last_position_inside() -> None:
    """Placed at 46.5 and 48.5 m, then a frame without calibration (49.5 m: no world position), then 50.5 m:
    the crossing of 50 m is 3/4 of the way from 48.5 m (t = 0.1 s) to 50.5 m (t = 0.3 s), and so is its box,
    from the 48.5 m box, not the unplaced 49.5 m one (height 320 * 1.75 / d px)."""
    from stmot_ros.core.calibration import EgoPose
    cam, tracker, box = _road(safe_distance=50.0)
    for k, (d, placed) in enumerate([(46.5, True), (48.5, True), (49.5, False), (50.5, True)]):
        tracker.step(FrameInput(Detections(box(d), np.array([1.0])), camera=cam if placed else None,
                                ego_pose=EgoPose(0.1 * k, 0.0, 0.0, 0.0) if placed else None))
    (e,) = tracker.exits
    assert abs(e.time - 0.25) < 0.005 and abs(e.ended_after_s - 0.05) < 0.005
    expected = box(48.5)[0] + 0.75 * (box(50.5)[0] - box(48.5)[0])
    np.testing.assert_allclose(e.box, expected, atol=0.02)
    assert abs(e.box[3] - 320.0 * 1.75 / 50.0) < 0.01


def test_a_far_object_overlapping_in_the_image_does_not_end_a_track() -> None:
    """A track at 40 m whose detection is missed while a 70 m object overlaps it in the image: not an exit."""
    from stmot_ros.core.calibration import EgoPose
    cam, tracker, box = _road(safe_distance=50.0)
    for k in range(3):
        tracker.step(FrameInput(Detections(box(40.0), np.array([1.0])), camera=cam,
                                ego_pose=EgoPose(0.1 * k, 0.0, 0.0, 0.0)))
    near = box(40.0)
    foot70 = 240.0 + cam.fx * 1.5 / 70.0     # a box ending on this row stands 70 m away
    far = np.array([[near[0, 0], near[0, 1], near[0, 2], foot70 - near[0, 1]]])  # the upper part of the near box
    iou = float(iou_matrix(near, far)[0, 0])
    assert iou >= tracker.config.second_pass_iou, iou  # the overlap alone would end the track
    tracker.step(FrameInput(Detections(far, np.array([1.0])), camera=cam, ego_pose=EgoPose(0.3, 0, 0, 0)))
    assert tracker.exits == [] and len(tracker.tracks) == 1


@pytest.mark.parametrize("rule", ["gate", "paper"])
def test_the_association_rule_decides_what_the_threshold_does(rule: str) -> None:
    """One object whose colour changes from red to blue at frame 3, in place. 'gate': the unlike pair is rejected
    and a new track starts. 'paper': the pair inside the search circle is still the track's result, and its
    colour model is not updated by it (only pairs at or above the threshold update the models)."""
    rng = np.random.default_rng(1)
    background = rng.integers(90, 140, size=(H, W, 3)).astype(np.uint8)
    red, blue = _textured((40, 40, 200), rng), _textured((200, 60, 30), rng)
    cfg = preset("paper").replace(temporal=False, min_confidence=0.0, min_hits=1, association_rule=rule)
    tracker = Tracker(cfg)
    box = np.array([[100.0, 80.0, BOX_W, BOX_H]])
    ids, models = [], []
    for k in range(6):
        img = background.copy()
        img[80:80 + int(BOX_H), 100:100 + int(BOX_W)] = red if k < 3 else blue
        outs = tracker.step(FrameInput(Detections(box, np.array([50.0])), img))
        ids.append([o.track_id for o in outs])
        models.append(tracker.tracks[0].spatial.mean.copy())
    if rule == "gate":
        assert ids[:3] == [[1], [1], [1]] and ids[3] == [2]
    else:
        assert ids == [[1]] * 6 and len(tracker.tracks) == 1
        np.testing.assert_array_equal(models[5], models[2])  # the blue frames did not update the red model


def test_a_fixed_high_confidence_lets_low_detections_only_extend_confirmed_tracks() -> None:
    """Scores 5 then 1.5 with high_confidence 2: the track confirmed on the high detections goes on through the
    low ones (second pass); a low detection alone never starts a track. Without high_confidence both are
    high and the lone low object gets a track too."""
    cfg = preset("default").replace(spatial=False, adaptive_confidence=False, min_confidence=1.0, min_hits=2,
                                    fast_confirm_quantile=1.0, report_score_quantile=0.0, report_max_misses=0,
                                    report_detection_box=True)

    def run(config: Any) -> list[list[tuple[int, float]]]:
        tracker, out = Tracker(config), []
        for k in range(6):
            boxes = np.array([[100.0 + 2 * k, 50, BOX_W, BOX_H], [300.0, 50, BOX_W, BOX_H]])
            scores = np.array([5.0 if k < 3 else 1.5, 1.5])
            out.append([(o.track_id, float(o.box[0])) for o in tracker.step(FrameInput(Detections(boxes, scores)))])
        return out

    fixed = run(cfg.replace(high_confidence=2.0))
    assert fixed[1:] == [[(1, 102.0 + 2 * k)] for k in range(5)]  # one track, through frames 3-5 (score 1.5)
    assert [len(frame) for frame in run(cfg)[1:]] == [2] * 5  # the lone 1.5 object is tracked too


def test_box_width_scale_narrows_the_detections_about_their_centres() -> None:
    """A 40 px wide detection at x 100 with box_width_scale 0.5 is tracked and reported 20 px wide at x 110; two
    boxes that overlap at IoU 0.6 only at full width (NMS 0.5) both survive the narrowing (IoU 1/3)."""
    cfg = preset("default").replace(spatial=False, adaptive_confidence=False, min_hits=1, nms_iou=0.5,
                                    report_score_quantile=0.0, report_detection_box=True, box_width_scale=0.5)
    tracker = Tracker(cfg)
    for k in range(3):
        boxes = np.array([[100.0, 50.0, 40.0, 80.0], [110.0, 50.0, 40.0, 80.0]])  # IoU 30/50 wide, 10/30 narrow
        outs = tracker.step(FrameInput(Detections(boxes, np.array([5.0, 4.0]))))
        assert sorted(o.box.tolist() for o in outs) == [[110.0, 50.0, 20.0, 80.0], [120.0, 50.0, 20.0, 80.0]], k
    wide = Tracker(cfg.replace(box_width_scale=1.0))
    assert [o.box.tolist() for o in wide.step(FrameInput(Detections(boxes, np.array([5.0, 4.0]))))] == \
        [[100.0, 50.0, 40.0, 80.0]]


def test_learning_left_for_later_gives_the_same_tracks_and_models() -> None:
    """step(learn=False) reports the same tracks; the models wait for learn() (or the next step) and then equal
    those of step() - new tracks, a target hidden past max_age (its track retired) and the crossing included."""
    cfg = preset("default").replace(spatial=True, temporal=True, adaptive_confidence=False, max_age=4)
    scene = _scene(60)
    now, later = Tracker(cfg), Tracker(cfg)
    for k, (img, boxes) in enumerate(scene):
        keep = np.array([not (20 <= k < 30 and i == 0) for i in range(len(boxes))])
        frame = FrameInput(Detections(boxes[keep], np.full(int(keep.sum()), 50.0)), img)
        a, b = now.step(frame), later.step(frame, learn=False)
        assert [(o.track_id, o.box.tolist()) for o in a] == [(o.track_id, o.box.tolist()) for o in b], k
        if k == 0:  # the new tracks' colour models are not made yet
            assert [t.spatial is None for t in later.tracks] == [True, True]
        if k % 2:  # on even frames the next step learns first
            later.learn()
            later.learn()  # nothing left to learn
            for s, t in zip(now.tracks, later.tracks):
                assert s.track_id == t.track_id and s.spatial is not None and t.spatial is not None
                np.testing.assert_array_equal(s.spatial.mean, t.spatial.mean)
                assert (s.temporal is None) == (t.temporal is None)  # no flow on the first frame
                if s.temporal is not None and t.temporal is not None:
                    np.testing.assert_array_equal(s.temporal.mean, t.temporal.mean)
            np.testing.assert_array_equal(now._ilda.feature_weights(cfg.ilda_blend),
                                          later._ilda.feature_weights(cfg.ilda_blend))
    assert now._next_id == later._next_id > 3  # the hidden target came back as a new track


@pytest.mark.parametrize("learn_at_once", [True, False])
def test_the_learning_keeps_the_order_matched_solve_spawned_retired(learn_at_once: bool) -> None:
    """Frame 4: A (track 1) is matched, B (track 2, max_age 0) is gone and retired, C is new (track 3): ILDA takes
    A's histogram, is solved, takes C's, then lets B go - in that order, and only in learn() when it is left for
    later."""
    cfg = preset("default").replace(spatial=True, temporal=False, adaptive_confidence=False, min_hits=1,
                                    max_age=0, fast_confirm_quantile=1.0)
    rng = np.random.default_rng(5)
    img = rng.integers(0, 255, size=(H, W, 3)).astype(np.uint8)
    a, b, c = [20.0, 50, BOX_W, BOX_H], [200.0, 50, BOX_W, BOX_H], [380.0, 50, BOX_W, BOX_H]
    tracker = Tracker(cfg)
    calls: list[tuple[Any, ...]] = []
    ilda = tracker._ilda
    update, solve, remove = ilda.update, ilda.solve, ilda.remove_class
    ilda.update = lambda label, x: (calls.append(("update", label)), update(label, x))[1]  # type: ignore[method-assign]
    ilda.solve = lambda: (calls.append(("solve",)), solve())[1]  # type: ignore[method-assign]
    ilda.remove_class = lambda label: (calls.append(("remove", label)), remove(label))[1]  # type: ignore[method-assign]
    for k in range(5):
        boxes = np.array([a, b] if k < 4 else [a, c])
        calls.clear()
        tracker.step(FrameInput(Detections(boxes, np.full(2, 50.0)), img), learn=learn_at_once)
        if not learn_at_once:
            assert calls == []
            tracker.learn()
    assert calls == [("update", 1), ("solve",), ("update", 3), ("remove", 2)]


@pytest.mark.parametrize("compensate", [False, True])
def test_image_motion_keeps_a_track_through_a_pan_its_detections_missed(compensate: bool) -> None:
    """A standing object seen by a camera that stands for 12 frames, then pans while the object is not
    detected (its image moves 15 px a frame for 4 frames) and stops: the object is found again 60 px from
    where it was, which its predicted box (standing) does not overlap. Moving the prediction by the camera's
    motion from the images keeps its id; without, a new track starts. The colour term is on (the images are
    read for it) but too light to match alone; no calibration."""
    import cv2
    rng = np.random.default_rng(3)
    world = cv2.resize(rng.integers(0, 255, (H // 8, (W + 200) // 8, 3), dtype=np.uint8), (W + 200, H),
                       interpolation=cv2.INTER_CUBIC)
    cfg = preset("default").replace(adaptive_confidence=False, weight_spatial=0.05, fast_confirm_quantile=1.0,
                                    min_hits=2, report_detection_box=True, image_motion_compensation=compensate)
    tracker = Tracker(cfg)
    pan = [0] * 12 + [15, 30, 45, 60] + [60] * 4  # how far the camera has turned: the image moves by it
    seen = [True] * 12 + [False] * 4 + [True] * 4
    ids = []
    for offset, visible in zip(pan, seen):
        image = np.ascontiguousarray(world[:, 100 - offset:100 - offset + W])
        x = 200.0 + offset  # the object's box in this image
        boxes = np.array([[x, 80.0, BOX_W, BOX_H]]) if visible else np.zeros((0, 4))
        outs = tracker.step(FrameInput(Detections(boxes, np.full(len(boxes), 50.0)), image))
        ids.append(outs[0].track_id if outs and visible else None)
    assert ids[11] is not None and ids[-1] is not None
    assert (ids[-1] == ids[11]) is compensate


def test_the_camera_motion_is_not_estimated_without_an_image_feature_and_forgets_a_skipped_frame() -> None:
    """With spatial and temporal off the images are not read offline, so the camera motion is not estimated
    from an image the node happens to have; a frame it is not estimated for (here: the odometry moved) drops
    the image it kept, so that the next estimate does not compare with a frame from long before."""
    from stmot_ros.core.calibration import CameraModel, EgoPose
    image = np.random.default_rng(0).integers(0, 255, (H, W, 3), dtype=np.uint8)
    none = Tracker(preset("default").replace(spatial=False, temporal=False))
    none.step(FrameInput(Detections.empty(), image))
    assert none._camera_motion._prev is None
    tracker = Tracker(preset("default"))
    cam = CameraModel.from_fov(W, H, 90.0, mount_height=1.5, pitch=0.0)
    tracker.step(FrameInput(Detections.empty(), image, cam, EgoPose(0.0, 0.0, 0.0, 0.0)))
    assert tracker._camera_motion._prev is not None  # the first pose: the odometry gives no motion yet
    tracker.step(FrameInput(Detections.empty(), image, cam, EgoPose(0.1, 1.0, 0.0, 0.0)))
    assert tracker._camera_motion._prev is None  # the vehicle moved: the odometry's compensation decides
    tracker.step(FrameInput(Detections.empty(), image))
    tracker.reset()
    assert tracker._camera_motion._prev is None


def test_an_odometry_that_stands_still_leaves_the_camera_motion_to_the_images() -> None:
    """The placeholder odometry of a converted MOTChallenge bag (the same pose every frame) says nothing of a
    camera that moves: the pan is followed from the images as without calibration, with the same boxes."""
    import cv2

    from stmot_ros.core.calibration import CameraModel, EgoPose
    rng = np.random.default_rng(3)
    world = cv2.resize(rng.integers(0, 255, (H // 8, (W + 200) // 8, 3), dtype=np.uint8), (W + 200, H),
                       interpolation=cv2.INTER_CUBIC)
    cfg = preset("default").replace(adaptive_confidence=False, fast_confirm_quantile=1.0, min_hits=2)
    cam = CameraModel.from_fov(W, H, 60.0, mount_height=1.5, pitch=0.0)
    outputs = []
    for calibrated in (False, True):
        tracker, boxes_out = Tracker(cfg), []
        for k, offset in enumerate([0] * 5 + [10, 20, 30, 40]):
            image = np.ascontiguousarray(world[:, 100 - offset:100 - offset + W])
            dets = Detections(np.array([[200.0 + offset, 80.0, BOX_W, BOX_H]]), np.array([50.0]))
            pose = EgoPose(k * 0.1, 0.0, 0.0, 0.0) if calibrated else None
            outs = tracker.step(FrameInput(dets, image, cam if calibrated else None, pose))
            boxes_out.append([o.box.tolist() for o in outs])
        outputs.append(boxes_out)
    assert outputs[0] == outputs[1]
    assert outputs[0][-1] and outputs[0][-1][0][0] == pytest.approx(240.0, abs=3.0)


def test_report_misses_grow_with_the_associations_up_to_the_maximum() -> None:
    cfg = preset("default").replace(report_max_misses=2, report_misses_per_hit=0.25)
    assert [report_misses(cfg, hits) for hits in range(1, 11)] == [0, 0, 0, 1, 1, 1, 1, 2, 2, 2]
    assert report_misses(cfg.replace(report_misses_per_hit=0.0), 1) == 2  # 0: the maximum for every track
    assert report_misses(cfg.replace(report_max_misses=5, report_misses_per_hit=0.1), 30) == 3  # not 2.9999...


@pytest.mark.parametrize("per_hit, bridged", [(0.25, 1), (0.0, 2)])
def test_a_young_track_is_bridged_through_fewer_missed_frames(per_hit: float, bridged: int) -> None:
    """Seen for 5 frames (4 confirm it), then hidden: one predicted frame at 0.25 per association, else
    report_max_misses (2)."""
    cfg = preset("default").replace(adaptive_confidence=False, fast_confirm_quantile=1.0, report_max_misses=2,
                                    report_misses_per_hit=per_hit, still_camera_motion=0.0)
    scene = [(img, boxes[:1]) for img, boxes in _scene(12)]
    ids = _ids_per_object(Tracker(cfg), scene, drop=lambda k, i: k >= 5)
    tid = ids[4][0]
    assert tid is not None and ids[3][0] == tid  # confirmed at the fourth association
    assert [ids[k][0] for k in range(5, 9)] == [tid] * bridged + [None] * (4 - bridged)


def test_a_class_override_sets_its_own_per_association_limit() -> None:
    cfg = preset("default").replace(class_overrides={"pedestrian": {"report_misses_per_hit": 0.0}})
    assert report_misses(cfg.for_class("pedestrian"), 1) == 2 and report_misses(cfg.for_class("car"), 1) == 0


def test_report_misses_while_the_camera_stands_still() -> None:
    cfg = preset("default").replace(report_max_misses=2, report_max_misses_still=6, report_misses_per_hit=0.25)
    assert [report_misses(cfg, hits, still=True) for hits in (4, 12, 24, 40)] == [1, 3, 6, 6]
    assert [report_misses(cfg, hits, still=False) for hits in (4, 12, 24, 40)] == [1, 2, 2, 2]


@pytest.mark.parametrize("still_camera_motion, bridged", [(0.005, 6), (0.0, 2)])
def test_in_a_standing_scene_a_long_track_is_bridged_longer(still_camera_motion: float, bridged: int) -> None:
    """The background does not move, so the camera motion from the images is the identity: a target seen for 24
    frames, then hidden, is reported through report_max_misses_still (6) predicted frames; with
    still_camera_motion 0 the camera never counts as still (report_max_misses, 2)."""
    cfg = preset("default").replace(adaptive_confidence=False, still_camera_motion=still_camera_motion)
    assert (cfg.report_max_misses, cfg.report_max_misses_still, cfg.report_misses_per_hit) == (2, 6, 0.25)
    scene = [(img, boxes[:1]) for img, boxes in _scene(36, speed=2.0)]
    gap = range(24, 32)
    ids = _ids_per_object(Tracker(cfg), scene, drop=lambda k, i: k in gap)
    tid = ids[23][0]
    assert tid is not None
    assert [ids[k][0] for k in gap] == [tid] * bridged + [None] * (len(gap) - bridged)


def test_in_a_standing_scene_the_filtered_size_follows_the_detections_less() -> None:
    """The detector's box height jitters (80 / 96 px) about a walking target: while the images show the camera
    standing still (every frame but the first, which has no estimate), the size is measured with
    std_measurement_size_still (0.45 of the height), so the reported height swings less than with the moving
    camera's std_measurement (0.15: still_camera_motion 0, never still); the centre is filtered alike. With
    std_measurement_size_still 0.15 (set from the start, or by reconfigure) the standing camera's boxes are the
    moving one's, and the node's multi-class tracker gives the same boxes as the tracker."""
    base = preset("default").replace(adaptive_confidence=False)
    assert (base.std_measurement, base.std_measurement_size_still) == (0.15, 0.45)
    scene = _scene(30, speed=2.0)

    def boxes(tracker: Any) -> np.ndarray:
        out = []
        for k, (img, truth) in enumerate(scene):
            box = truth[:1].copy()
            box[0, 3] = 80.0 if k % 2 == 0 else 96.0
            reported = tracker.step(FrameInput(Detections(box, np.array([50.0])), img))
            out.append(reported[0].box if reported else np.full(4, np.nan))
        return np.array(out)

    still, moving = boxes(Tracker(base)), boxes(Tracker(base.replace(still_camera_motion=0.0)))
    swing = lambda b: np.abs(np.diff(b[10:, 3])).mean()  # noqa: E731
    assert swing(still) < 0.75 * swing(moving)  # 1.3 against 2.1 px a frame
    assert np.abs((still[:, 0] + still[:, 2] / 2) - (moving[:, 0] + moving[:, 2] / 2)).max() < 0.5
    # the second frame is the first the camera counts as still, and its own estimate decides the noise
    assert np.array_equal(still[0], moving[0]) and abs(still[1, 3] - moving[1, 3]) > 1.0
    same = base.replace(std_measurement_size_still=0.15)
    assert np.array_equal(boxes(Tracker(same)), moving)
    reconfigured = Tracker(base)
    reconfigured.reconfigure(same)
    assert np.array_equal(boxes(reconfigured), moving)
    assert np.array_equal(boxes(MultiClassTracker(base)), still)


def _near_camera_scene(frames: int, near_from: int, moving: range = range(0)) -> list[tuple[np.ndarray, Detections]]:
    """A standing camera (one textured background, 240 rows): three people walking towards it at the left,
    their feet 2 rows lower each frame from rows 120, 135 and 150, their heights on the line h = row - 100,
    and from frame ``near_from`` on a person near the camera at the right detected as legs only: a 20 x 60 box
    with its foot at row 235, where the line says 135 px (over half the image and the tallest box taught, 128
    px, and 60 < 0.8 * 135). In the ``moving`` frames the camera pans 6 px a frame (then stands again)."""
    rng = np.random.default_rng(3)
    background = rng.integers(60, 200, size=(H, W, 3)).astype(np.uint8)
    out = []
    for k in range(frames):
        feet = 120.0 + 2.0 * k + np.array([0.0, 15.0, 30.0])
        heights = feet - 100.0
        boxes = [[10.0 + 90.0 * i, f - h, 0.4 * h, h] for i, (f, h) in enumerate(zip(feet, heights))]
        if k >= near_from:
            boxes.append([400.0, 175.0, 20.0, 60.0])
        pan = 6 * (min(k, moving.stop - 1) - moving.start + 1) if len(moving) and k >= moving.start else 0
        out.append((np.roll(background, pan, axis=1), Detections(np.array(boxes), np.full(len(boxes), 50.0))))
    return out


def _near_box(tracker: Any, scene: list[tuple[np.ndarray, Detections]], images: bool = True,
              change: Callable[[Any, int], None] = lambda t, k: None) -> np.ndarray:
    """The box reported for the near person in the first frame it is reported (NaN: never)."""
    for k, (img, dets) in enumerate(scene):
        change(tracker, k)
        for out in tracker.step(FrameInput(dets, img if images else None)):
            if out.box[0] + out.box[2] / 2.0 > 380.0:
                return out.box
    return np.full(4, np.nan)


def test_a_person_near_a_standing_camera_detected_in_part_is_reported_at_the_line_height() -> None:
    """The line is learnt from the people farther away while the camera stands still; the legs box near the
    camera is raised to it (135 px, width 20 * 2.25, bottom row and centre kept) before tracking, so the track
    is born and reported at that size. A moving camera (still_camera_motion 0), a frame without an image, or
    height_line off leave the legs box; a reconfigured window, a reset or switching it off and on forgets the
    line, and so does a camera that moved for 5 frames in a row (not one that moved for 4); the node's
    multi-class tracker raises it as the tracker does."""
    base = preset("default")
    assert (base.height_line, base.height_line_ratio, base.height_line_min_fraction) == (True, 0.8, 0.5)
    scene = _near_camera_scene(40, near_from=25)
    raised = np.array([387.5, 100.0, 45.0, 135.0])
    legs = np.array([400.0, 175.0, 20.0, 60.0])
    assert np.allclose(_near_box(Tracker(base), scene), raised)
    assert np.allclose(_near_box(MultiClassTracker(base), scene), raised)
    assert np.allclose(_near_box(Tracker(base.replace(still_camera_motion=0.0)), scene), legs)
    assert np.allclose(_near_box(Tracker(base.replace(height_line=False)), scene), legs)
    assert np.allclose(_near_box(Tracker(base.replace(spatial=False)), scene, images=False), legs)
    assert np.allclose(_near_box(Tracker(base.replace(height_line_min_fraction=0.6)), scene), legs)  # 135 < 144
    assert np.allclose(_near_box(Tracker(base.replace(height_line_ratio=0.4)), scene), legs)  # 60 > 0.4 * 135
    assert np.allclose(_near_box(Tracker(base), scene, change=lambda t, k: t.reset() if k == 24 else None), legs)
    assert np.allclose(_near_box(Tracker(base), _near_camera_scene(40, 25, moving=range(18, 23))), legs)
    assert np.allclose(_near_box(Tracker(base), _near_camera_scene(40, 25, moving=range(18, 22))), raised)
    off = base.replace(height_line=False)
    toggle = lambda t, k: t.reconfigure(off if k == 21 else base) if k in (21, 24) else None  # noqa: E731
    assert np.allclose(_near_box(Tracker(base), scene, change=toggle), legs)  # switched on again: learnt anew
    other = base.replace(height_line_window=300)
    forget = lambda t, k: t.reconfigure(other) if k == 24 else None  # noqa: E731
    assert np.allclose(_near_box(Tracker(base), scene, change=forget), legs)
    assert np.allclose(_near_box(Tracker(base), scene, change=lambda t, k: t.reconfigure(base)), raised)
