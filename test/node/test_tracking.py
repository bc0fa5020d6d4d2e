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
