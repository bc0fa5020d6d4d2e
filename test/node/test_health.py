"""The diagnostics' values and health rules (no DDS)."""
from __future__ import annotations

import dataclasses

from stmot_ros.node.health import diagnostic_values, status
from stmot_ros.node.params import NodeSettings
from stmot_ros.node.stats import NodeStats
from stmot_ros.node.sync import SyncCounters

NOW = 1000.0


def _values(stats: NodeStats, pairing: SyncCounters | None = None, calibrated: bool = True) -> dict[str, object]:
    return diagnostic_values(stats, pairing or SyncCounters(), NOW, live_tracks=2, output_lag=0, waiting_frames=0,
                             calibrated=calibrated, qos_incompatible=0, tracks_publishers=1)


def _streaming(*topics: str) -> NodeStats:
    stats = NodeStats()
    for topic in topics:
        for k in range(10):
            stats.tick(topic, NOW - 1.0 + k / 10)
    return stats


def test_every_key_is_reported() -> None:
    stats = _streaming("image", "detections")
    stats.drop("bad_boxes", 3)
    stats.frames = 5
    values = _values(stats, SyncCounters(unpaired_images=1, late=2))
    assert list(values) == [
        "rate_detections_hz", "rate_image_hz", "frames", "live_tracks", "processing_p50_ms", "processing_p99_ms",
        "latency_p50_ms", "latency_p99_ms", "unpaired_images", "unpaired_detections", "late", "overflow", "resets",
        "output_lag_frames", "early_flushes", "odom_wait_timeouts", "first_inputs_wait_timeouts", "waiting_frames",
        "calibrated", "dropped_bad_boxes", "qos_incompatible", "tracks_publishers"]
    assert values["frames"] == 5 and values["late"] == 2 and values["dropped_bad_boxes"] == 3
    assert values["rate_image_hz"] == 9.0  # 9 intervals in the last second


def test_rules_in_order() -> None:
    s = NodeSettings()
    assert status(_values(NodeStats()), s, frames=0) == ("OK", "waiting for input")
    assert status(_values(NodeStats()), s, frames=3) == ("WARN", "no input")
    assert status(_values(_streaming("image")), s, 3) == \
        ("ERROR", "images arrive but no detections: check the detections topic")
    assert status(_values(_streaming("detections")), s, 3)[1].startswith("detections arrive but no images")
    both = _streaming("image", "detections")
    assert status(_values(both), s, 3) == ("OK", "tracking")
    assert status(_values(both, calibrated=False), s, 3) == ("WARN", "calibration off (no camera_info or odometry)")
    assert status(_values(both, calibrated=False), dataclasses.replace(s, calibrate=False), 3) == ("OK", "tracking")
    both.processing_ms.add(80.0)
    level, message = status(_values(both, SyncCounters(unpaired_detections=2)), s, 3)
    assert level == "WARN" and message == ("processing p99 80.0 ms > 50.0 ms; 2 unpaired message(s): stamps of "
                                           "image and detections differ (raise sync_slop?)")


def test_qos_and_a_second_publisher_come_first() -> None:
    s, ok = NodeSettings(), _values(_streaming("image", "detections"))
    assert status(ok, s, 3, ["/image: publisher /cam has incompatible QoS (x)"]) == \
        ("WARN", "/image: publisher /cam has incompatible QoS (x)")
    bad = _values(_streaming("image"))
    assert status(bad, s, 3, ["q"]) == ("ERROR", "q; images arrive but no detections: check the detections topic")
    assert status(ok, s, 3, ["q"], "two nodes") == ("ERROR", "two nodes; q")
    assert status(ok, s, 3, [], "two nodes") == ("ERROR", "two nodes")
