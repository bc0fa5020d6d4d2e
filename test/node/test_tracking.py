"""The tracker and its output lag in the node, fed frames directly (no DDS)."""
from __future__ import annotations

from typing import Any

import numpy as np

from msg_adapters.vision import DetectionRows
from stmot_ros.core.config import preset
from stmot_ros.core.detection import Detections
from stmot_ros.node.inputs import DecodedImage, ParsedDetections
from stmot_ros.node.stats import NodeStats
from stmot_ros.node.tracking import FrameMeta, TrackingPipeline
from test.node.fakes import FakeClock
from test.node.harness import scene_frame

NS = 1_000_000_000
T0 = 1_700_000_000 * NS
PERIOD = NS // 25


class Inputs:
    """Detections as they are, no calibration; records what was asked."""

    def __init__(self) -> None:
        self.asked: list[int] = []

    def tracker_detections(self, parsed: ParsedDetections) -> Detections:
        return Detections(parsed[0].boxes, parsed[0].scores)

    def inputs(self, stamp_ns: int) -> tuple[None, None]:
        self.asked.append(stamp_ns)
        return None, None


class Run:
    def __init__(self, name: str = "default", keep_image: bool = False, **changes: Any) -> None:
        self.clock, self.stats, self.inputs = FakeClock(), NodeStats(), Inputs()
        self.published: list[tuple[FrameMeta, list[Any], set[int]]] = []
        cfg = preset(name).replace(**changes) if changes else preset(name)
        self.p = TrackingPipeline(cfg, self.inputs, self.inputs, self.stats,
                                  lambda frame, outputs, live: self.published.append((frame, list(outputs), live())),
                                  lambda: keep_image, self.clock)

    def frame(self, k: int, pixels: bool = True) -> None:
        img, boxes = scene_frame(k)
        stamp = T0 + k * PERIOD
        rows = DetectionRows(stamp, "camera", boxes, np.full(len(boxes), 50.0), ("",) * 2, ("",) * 2)
        self.p.process(stamp, DecodedImage("camera", img if pixels else None, 0.001), ParsedDetections(rows, 0))
        self.clock.t += 0.04

    def stamps(self) -> list[int]:
        return [(f.stamp_ns - T0) // PERIOD for f, _, _ in self.published]


def test_online_each_frame_is_published_at_once_with_its_tracks() -> None:
    run = Run()
    for k in range(10):
        run.frame(k)
    assert run.stamps() == list(range(10)) and run.inputs.asked == [T0 + k * PERIOD for k in range(10)]
    frame, outputs, live = run.published[-1]
    assert frame.frame_id == "camera" and frame.image is None  # no debug image: the pixels are not kept
    assert len(outputs) == 2 and {o.track_id for o in outputs} <= live
    assert run.stats.frames == 10 and len(run.stats.processing_ms) == 10 and run.p.confirmed_tracks() == 2
    assert min(run.stats.processing_ms._samples) >= 1.0  # the decoding (1 ms here) counts


def test_the_debug_image_keeps_the_pixels() -> None:
    run = Run(keep_image=True)
    run.frame(0)
    assert run.published[0][0].image is not None


def test_a_frame_without_pixels_is_dropped_when_features_need_them() -> None:
    run = Run()
    run.frame(0, pixels=False)
    assert run.published == [] and run.stats.dropped == {"bad_image": 1} and run.stats.frames == 0
    plain = Run(spatial=False, temporal=False)  # boxes only: tracked without the image
    plain.frame(0, pixels=False)
    assert plain.stamps() == [0]


def test_output_lag_holds_frames_back_flushes_when_idle_and_counts_an_early_flush() -> None:
    run = Run("near-online")
    assert run.p.lag == 5
    for k in range(8):
        run.frame(k)
    assert run.stamps() == [0, 1, 2]
    run.p.flush_if_idle(flush_timeout=0.5)
    assert run.stamps() == [0, 1, 2]                       # 0.04 s since the last frame: not idle
    run.clock.t += 0.5
    run.p.flush_if_idle(flush_timeout=0.5)
    assert run.stamps() == list(range(8)) and run.stats.early_flushes == 0
    run.frame(8)                                           # the stream resumes: that flush was early
    assert run.stats.early_flushes == 1


def test_reconfigure_and_reset() -> None:
    run = Run("near-online")
    for k in range(7):
        run.frame(k)
    assert run.stamps() == [0, 1]
    run.p.reconfigure(run.p.config.replace(max_age=3))     # same lag: nothing is flushed
    assert run.stamps() == [0, 1] and run.p.config.max_age == 3
    run.p.reconfigure(run.p.config.replace(output_lag=0))  # another lag: what is held back goes out first
    assert run.stamps() == list(range(7)) and run.p.lag == 0
    run.frame(7)
    assert run.stamps()[-1] == 7
    run.p.reset()
    assert run.p.confirmed_tracks() == 0 and run.p.live_ids() == set()


class LabelledInputs(Inputs):
    """Detections with their class ids as labels, as the node's reader gives them."""

    def tracker_detections(self, parsed: ParsedDetections) -> Detections:
        from stmot_ros.node.inputs import labels_of
        return Detections(parsed[0].boxes, parsed[0].scores, labels_of(parsed[0].class_ids, "pedestrian"))


def _labelled_run() -> tuple[TrackingPipeline, list[tuple[FrameMeta, list[Any], set[int]]]]:
    inputs, published = LabelledInputs(), []
    p = TrackingPipeline(preset("default"), inputs, inputs, NodeStats(),
                         lambda frame, outputs, live: published.append((frame, list(outputs), live())),
                         lambda: False, FakeClock())
    return p, published


def _rows(k: int, boxes: np.ndarray, classes: tuple[str, ...], frame_id: str = "camera") -> ParsedDetections:
    return ParsedDetections(DetectionRows(T0 + k * PERIOD, frame_id, boxes, np.full(len(boxes), 50.0), classes,
                                          ("",) * len(boxes)), 0)


def test_without_an_image_the_frame_is_tracked_in_the_arrays_frame() -> None:
    """use_images false: the image is None; the frame is tracked with the spatial feature on but skipped (not
    dropped as a frame whose image failed), in the detection array's frame id, as the offline tracker does."""
    from stmot_ros.core.multiclass import MultiClassTracker
    from stmot_ros.core.tracker import FrameInput
    p, published = _labelled_run()
    assert p.config.spatial
    offline = MultiClassTracker(preset("default"))
    for k in range(12):
        _, boxes = scene_frame(k)
        p.process(T0 + k * PERIOD, None, _rows(k, boxes, ("", ""), "base_camera"))
        want = offline.step(FrameInput(Detections(boxes, np.full(2, 50.0), np.array(["pedestrian"] * 2, dtype=object)),
                                       None))
        got = published[-1][1]
        assert [(o.track_id, o.box.tolist(), o.label) for o in got] == \
            [(o.track_id, o.box.tolist(), o.label) for o in want]
    assert len(published) == 12 and published[-1][0].frame_id == "base_camera" and len(published[-1][1]) == 2


def test_two_classes_never_share_a_track_and_each_keeps_its_class() -> None:
    """A car's box taken over by a pedestrian at frame 8 (the same place and motion): a single-class tracker
    would extend the car's track; here the pedestrian starts its own, and the car's track stays a car. Empty
    arrays in between make no unlabelled class."""
    p, published = _labelled_run()
    for k in range(16):
        box = np.array([[40.0 + 3 * k, 60.0, 24.0, 64.0]])
        p.process(T0 + k * PERIOD, None, _rows(k, box, ("car",) if k < 8 else ("pedestrian",)))
        if k == 10:
            p.process(T0 + k * PERIOD + PERIOD // 2, None, _rows(k, np.zeros((0, 4)), ()))
    classes: dict[int, set[str | None]] = {}
    for _, outputs, _ in published:
        for o in outputs:
            classes.setdefault(o.track_id, set()).add(o.label)
    assert sorted(map(sorted, classes.values())) == [["car"], ["pedestrian"]], classes  # type: ignore[type-var]
    assert p.tracker.classes == ["car", "pedestrian"]
    car = next(t for t, c in classes.items() if c == {"car"})
    assert all(o.label == "pedestrian" for o in published[-1][1]) and car not in {o.track_id for o in
                                                                                   published[-1][1]}


def test_a_frame_is_published_before_the_tracker_learns_from_it() -> None:
    """The appearance models' update waits until the frame's tracks are out, and is done when process returns."""
    run = Run()
    pending: list[bool] = []
    publish = run.p._publish

    def publish_and_look(frame: FrameMeta, outputs: Any, live: Any) -> None:
        pending.append(any(t._learning is not None for t in run.p.tracker._trackers.values()))
        publish(frame, outputs, live)

    run.p._publish = publish_and_look
    for k in range(5):
        run.frame(k)
        assert all(t._learning is None for t in run.p.tracker._trackers.values())
    assert pending == [True] * 5
