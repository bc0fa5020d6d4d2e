"""What the node publishes for a frame, from its outputs (no DDS: the sinks are lists)."""
from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from msg_adapters.cdr import bgr8_image_cdr
from msg_adapters.factory import RosbagsFactory
from msg_adapters.typestore import typestore
from msg_adapters.vision import DETECTION_ARRAY, detection_array_rows
from stmot_ros.core.fixed_lag import TrackOutput
from stmot_ros.draw import draw_tracks
from stmot_ros.node.params import NodeSettings
from stmot_ros.node.publisher import TrackPublisher
from stmot_ros.node.stats import NodeStats
from stmot_ros.node.tracking import FrameMeta

NS = 1_000_000_000
T0 = 1_700_000_000 * NS


def _out(track_id: int, x: float, world: tuple[float, float] | None) -> Any:
    fields = {f.name: None for f in dataclasses.fields(TrackOutput)}
    fields.update(track_id=track_id, box=np.array([x, 20.0, 10.0, 30.0]), score=0.5, world_xy=world)
    return TrackOutput(**fields)


class Run:
    def __init__(self, **settings: Any) -> None:
        self.now = T0 + NS // 100
        self.tracks: list[bytes] = []
        self.markers: list[Any] = []
        self.images: list[bytes] = []
        self.exits: list[bytes] = []
        self.stats = NodeStats()
        self.pub = TrackPublisher(NodeSettings(**settings), RosbagsFactory(), self.stats, lambda: self.now,
                                  lambda: "odom", self.tracks.append, self.markers.append, self.images.append,
                                  self.exits.append)


def test_tracks_message_and_latency() -> None:
    run = Run(class_id="car")
    run.pub.publish(FrameMeta(T0, "cam", None), [_out(3, 5.0, (1.0, 2.0)), _out(9, 50.0, None)], lambda: {3, 9})
    msg = typestore().deserialize_cdr(run.tracks[0], DETECTION_ARRAY)
    rows = detection_array_rows(msg)
    assert (rows.stamp_ns, rows.frame_id, rows.ids, rows.class_ids) == (T0, "cam", ("3", "9"), ("car", "car"))
    np.testing.assert_array_equal(rows.boxes, [[5.0, 20.0, 10.0, 30.0], [50.0, 20.0, 10.0, 30.0]])
    positions = [(d.results[0].pose.pose.position.x, d.results[0].pose.pose.position.y) for d in msg.detections]
    assert positions == [(1.0, 2.0), (0.0, 0.0)]
    assert run.stats.latency_ms.p(50) == 10.0
    run.now = T0 - 1  # a clock behind the stamps (another time base): no latency recorded
    run.pub.publish(FrameMeta(T0, "cam", None), [], set)
    assert len(run.stats.latency_ms) == 1 and len(run.tracks) == 2
    assert len(typestore().deserialize_cdr(run.tracks[1], DETECTION_ARRAY).detections) == 0


def test_each_exit_is_a_message_stamped_at_its_crossing() -> None:
    from stmot_ros.core.track import TrackExit
    run = Run(class_id="object")
    exits = [TrackExit(4, 1_700_000_000.25, np.array([30.0, 1.5]), np.array([10.0, 20.0, 8.0, 6.0]),
                       np.array([31.0, 1.6]), 7.5, "car", ended_after_s=0.25),
             TrackExit(6, 1_700_000_000.3, np.array([-2.0, 29.9]), np.array([100.0, 40.0, 4.0, 9.0]),
                       np.array([-2.1, 30.5]), 0.25, None, ended_after_s=0.2)]
    run.pub.publish_exits(FrameMeta(T0 + NS // 2, "cam", None), exits)
    assert len(run.exits) == 2 and not run.tracks
    msgs = [typestore().deserialize_cdr(b, DETECTION_ARRAY) for b in run.exits]
    rows = [detection_array_rows(m) for m in msgs]
    # stamped at the frame that ended the track less the time since the crossing: exact to the ns, where the
    # crossing time itself is float seconds (0.24 us apart at 1.7e9 s)
    assert [(r.stamp_ns, r.frame_id, r.ids, r.class_ids) for r in rows] == [
        (T0 + NS // 4, "cam", ("4",), ("car",)), (T0 + 3 * NS // 10, "cam", ("6",), ("object",))]
    np.testing.assert_array_equal(rows[1].boxes, [[100.0, 40.0, 4.0, 9.0]])
    assert rows[0].scores.tolist() == [7.5]
    where = msgs[1].detections[0].results[0].pose.pose.position
    assert (where.x, where.y) == (-2.0, 29.9)


def test_class_id_and_frame_id_changes_take_new_encoders() -> None:
    run = Run()
    run.pub.publish(FrameMeta(T0, "cam", None), [_out(1, 5.0, None)], set)
    run.pub.settings = dataclasses.replace(run.pub.settings, class_id="cyclist")
    run.pub.publish(FrameMeta(T0 + 1, "cam2", None), [_out(1, 5.0, None)], set)
    first, second = (detection_array_rows(typestore().deserialize_cdr(t, DETECTION_ARRAY)) for t in run.tracks)
    assert (first.frame_id, first.class_ids) == ("cam", ("pedestrian",))
    assert (second.frame_id, second.class_ids) == ("cam2", ("cyclist",))


def test_markers_for_placed_tracks_and_delete_when_they_end() -> None:
    run = Run()
    live = {1, 2}
    run.pub.publish(FrameMeta(T0, "cam", None), [_out(1, 5.0, (1.0, 1.0)), _out(2, 9.0, None)], lambda: live)
    assert [(m.id, m.action) for m in run.markers[0].markers] == [(1, 0)]  # only placed tracks get one
    assert run.markers[0].markers[0].header.frame_id == "odom"
    run.pub.publish(FrameMeta(T0 + 1, "cam", None), [], lambda: live)
    assert len(run.markers) == 1  # nothing placed, nothing ended: no message
    live = {2}
    run.pub.publish(FrameMeta(T0 + 2, "cam", None), [], lambda: live)
    assert [(m.id, m.action) for m in run.markers[1].markers] == [(1, 2)]  # track 1 ended: DELETE
    run.pub.publish(FrameMeta(T0 + 3, "cam", None), [], lambda: live)
    assert len(run.markers) == 2  # deleted once
    run.pub.publish(FrameMeta(T0 + 4, "cam", None), [_out(2, 9.0, (3.0, 3.0))], lambda: live)
    run.pub.reset()  # the source restarted: the old markers are not deleted one by one
    live = set()
    run.pub.publish(FrameMeta(T0 + 5, "cam", None), [], lambda: live)
    assert len(run.markers) == 3
    off = Run(publish_markers=False)
    off.pub.publish(FrameMeta(T0, "cam", None), [_out(1, 5.0, (1.0, 1.0))], lambda: {1})
    assert off.markers == []


def test_debug_image_is_the_drawn_image_as_bgr8() -> None:
    img = np.random.default_rng(0).integers(0, 256, (60, 80, 3), dtype=np.uint8)
    outputs = [_out(4, 5.0, None)]
    run = Run(publish_debug_image=True)
    run.pub.publish(FrameMeta(T0, "cam", img), outputs, set)
    want = b"".join(bgr8_image_cdr(T0, "cam", draw_tracks(img, [(4, outputs[0].box)])))
    assert run.images == [want] and want != b"".join(bgr8_image_cdr(T0, "cam", img))
    run.pub.publish(FrameMeta(T0, "cam", None), outputs, set)  # no image kept: none published
    assert len(run.images) == 1
    off = Run(publish_debug_image=False)
    off.pub.publish(FrameMeta(T0, "cam", img), outputs, set)
    assert off.images == [] and len(off.tracks) == 1


def test_each_track_is_published_with_its_own_class() -> None:
    """A track's label is its class id in results[0]; a track of unlabelled detections (label None, or "" in
    an array where others have one) gets the class_id parameter."""
    run = Run(class_id="thing")
    outs = [dataclasses.replace(_out(1, 5.0, None), label="car"), dataclasses.replace(_out(2, 9.0, None),
                                                                                      label="cyclist"),
            _out(3, 20.0, None), dataclasses.replace(_out(4, 30.0, None), label="")]
    run.pub.publish(FrameMeta(T0, "cam", None), outs, set)
    run.pub.publish(FrameMeta(T0 + 1, "cam", None), [_out(5, 5.0, None)], set)
    labelled, plain = (detection_array_rows(typestore().deserialize_cdr(t, DETECTION_ARRAY)) for t in run.tracks)
    assert labelled.ids == ("1", "2", "3", "4") and labelled.class_ids == ("car", "cyclist", "thing", "thing")
    assert plain.class_ids == ("thing",)
