"""The diagnostics' values and health rules (no DDS)."""
from __future__ import annotations

import dataclasses

from stmot_ros.node.health import diagnostic_values, status
from stmot_ros.node.params import NodeSettings
from stmot_ros.node.stats import HEALTH_WINDOW, NodeStats
from stmot_ros.node.sync import SyncCounters

NOW = 1000.0
MS = 1_000_000


def _values(stats: NodeStats, pairing: SyncCounters | None = None, calibrated: bool = True) -> dict[str, object]:
    return diagnostic_values(stats, pairing or SyncCounters(), NOW, live_tracks=2, output_lag=0, waiting_frames=0,
                             calibrated=calibrated, qos_incompatible=0, tracks_publishers=1)


def _streaming(*topics: str, frames: int = 3) -> NodeStats:
    stats = NodeStats()
    for topic in topics:
        for k in range(10):
            stats.tick(topic, NOW - 1.0 + k / 10)
    stats.frames = frames
    return stats


def _status(stats: NodeStats, settings: NodeSettings | None = None, pairing: SyncCounters | None = None,
            **kw: object) -> tuple[str, str]:
    return status(_values(stats, pairing), settings or NodeSettings(), stats, **kw)  # type: ignore[arg-type]


def test_every_key_is_reported() -> None:
    stats = _streaming("image", "detections", frames=0)
    stats.drop("bad_boxes", 3)
    for ms in (5.0, 7.0):
        stats.processed(ms)
    for k in range(3):
        stats.period.add(k * 40 * MS)
    values = _values(stats, SyncCounters(unpaired_images=1, late=2))
    assert list(values) == [
        "rate_detections_hz", "rate_image_hz", "use_images", "frames", "live_tracks", "processing_p50_ms",
        "processing_p99_ms", "latency_p50_ms", "latency_p99_ms", "recent_processing_ms", "frame_period_ms",
        "unpaired_images", "unpaired_detections", "late", "overflow", "resets", "output_lag_frames", "early_flushes",
        "odom_wait_timeouts", "first_inputs_wait_timeouts", "waiting_frames", "calibrated",
        "uncalibrated_recent_frames", "odom_silent_s", "rejected_recent_images", "rejected_recent_detections",
        "runtime_changes", "runtime_changes_refused", "dropped_bad_boxes", "qos_incompatible", "tracks_publishers"]
    assert values["frames"] == 2 and values["late"] == 2 and values["dropped_bad_boxes"] == 3
    assert values["rate_image_hz"] == 9.0  # 9 intervals in the last second
    assert values["recent_processing_ms"] == 6.0 and values["frame_period_ms"] == 40.0


def test_rules_in_order() -> None:
    s = NodeSettings()
    assert _status(_streaming(frames=0)) == ("OK", "waiting for input")
    assert _status(_streaming()) == ("WARN", "no input")
    assert _status(_streaming("image")) == ("ERROR", "images arrive but no detections: check the detections topic")
    assert _status(_streaming("detections"))[1].startswith("detections arrive but no images")
    both = _streaming("image", "detections")
    assert _status(both) == ("OK", "tracking")
    assert _status(both, calibration_missing="no camera_info") == ("WARN", "calibration off (no camera_info)")
    assert _status(both, dataclasses.replace(s, calibrate=False), calibration_missing="no odometry") == \
        ("OK", "tracking")
    both.processing_ms.add(80.0)
    level, message = _status(both, pairing=SyncCounters(unpaired_detections=2))
    assert level == "WARN" and message == ("processing p99 80.0 ms > 50.0 ms; 2 unpaired message(s): stamps of "
                                           "image and detections differ (raise sync_slop?)")


def test_every_image_or_array_rejected_is_an_error_naming_the_reason() -> None:
    stats = _streaming("image", "detections", frames=0)
    for _ in range(5):
        stats.images.add("image not decoded: Image: unsupported encoding 'yuv422'")
        stats.detections.add(None)
    assert _status(stats) == ("ERROR", "every image of the last 5 rejected: image not decoded: Image: unsupported "
                                       "encoding 'yuv422'")
    stats.images.add(None)  # one good image: some rejected, a WARN
    assert _status(stats) == ("WARN", "5 of the last 6 images rejected: image not decoded: Image: unsupported "
                                      "encoding 'yuv422'")
    for _ in range(HEALTH_WINDOW):
        stats.detections.add("all 3 boxes invalid (non-finite or non-positive)")
    assert _status(stats) == ("ERROR", f"every detection array of the last {HEALTH_WINDOW} rejected: all 3 boxes "
                                       "invalid (non-finite or non-positive)")


def test_input_that_stopped_after_only_rejected_messages_stays_an_error() -> None:
    """A burst of rejected images, then silence: the diagnostics keep the ERROR (the last news) rather than
    falling back to "no input"."""
    stats = _streaming(frames=0)  # no recent input
    for _ in range(3):
        stats.images.add("image not decoded: Image: unsupported encoding 'yuv422'")
    assert _status(stats) == ("ERROR", "every image of the last 3 rejected: image not decoded: Image: unsupported "
                                       "encoding 'yuv422'; no input since")
    stats.images.add(None)
    assert _status(stats) == ("OK", "waiting for input")


def _overloaded(processing_ms: float, drops: int) -> NodeStats:
    stats = _streaming("image", "detections")
    for k in range(10):
        stats.period.add(k * 40 * MS)
        stats.processed(processing_ms)
    for _ in range(drops):
        stats.overload_drop()
    return stats


def test_overload_is_named_with_processing_time_and_frame_period_not_as_stamps() -> None:
    assert _status(_overloaded(20.0, 0)) == ("OK", "tracking")
    slow = _overloaded(155.0, 0)
    level, message = _status(slow, pairing=SyncCounters(unpaired_images=4))
    assert level == "WARN" and message == ("overloaded: processing 155.0 ms per frame against a frame period of "
                                           "40.0 ms; 4 unpaired message(s): messages lost while the node is "
                                           "overloaded")
    assert "sync_slop" not in message and "processing p99" not in message
    dropping = _overloaded(30.0, 5)  # fast enough on average, but frames waited too long
    assert _status(dropping, pairing=SyncCounters(unpaired_images=4)) == (
        "WARN", "overloaded: processing 30.0 ms per frame against a frame period of 40.0 ms; 5 of the last 15 frames "
                "dropped unprocessed to keep latency bounded (they waited over max_queue_delay 0.5 s); 4 unpaired "
                "message(s): messages lost while the node is overloaded")


def test_calibration_asked_for_but_missing_on_recent_frames_is_named() -> None:
    stats = _streaming("image", "detections")
    for _ in range(3):
        stats.calibration.add(None)
    assert _status(stats) == ("OK", "tracking")
    silent = "odometry silent for 3.2 s (newest sample 3.20 s before the frame): frames are processed uncalibrated"
    for _ in range(2):
        stats.calibration.add(silent)
    assert _status(stats, calibration_missing=None) == \
        ("WARN", f"calibration asked for but not applied on 2 of the last 5 frames: {silent}")
    stats.calibration.add("pose extrapolated (the nearest odometry sample is 0.12 s from the frame)")
    assert _status(stats)[1].startswith("calibration asked for but degraded on 3 of the last 6 frames: pose extra")
    assert _status(stats, dataclasses.replace(NodeSettings(), calibrate=False)) == ("OK", "tracking")


def test_qos_and_a_second_publisher_come_first() -> None:
    ok = _streaming("image", "detections")
    assert _status(ok, qos_lines=["/image: publisher /cam has incompatible QoS (x)"]) == \
        ("WARN", "/image: publisher /cam has incompatible QoS (x)")
    bad = _streaming("image")
    assert _status(bad, qos_lines=["q"]) == ("ERROR", "q; images arrive but no detections: check the detections "
                                                      "topic")
    assert _status(ok, qos_lines=["q"], duplicate="two nodes") == ("ERROR", "two nodes; q")
    assert _status(ok, duplicate="two nodes") == ("ERROR", "two nodes")


def test_one_message_of_the_second_kind_is_not_a_missing_topic() -> None:
    """At start-up images may have a rate while only one detection array came (no rate yet): that is not
    "images arrive but no detections" (it was reported so, and an ERROR flickered on a healthy start)."""
    stats = _streaming("image")
    stats.tick("detections", NOW)
    assert _values(stats)["rate_detections_hz"] == 0.0
    assert _status(stats) == ("OK", "tracking")
    early = _streaming()
    for k in range(3):  # images for 0.2 s and no detection yet: a start-up, not a missing topic
        early.tick("image", NOW - 0.2 + k / 10)
    early.frames = 0
    assert _status(early)[0] != "ERROR"
    stats.detections.add("detection array rejected: boxes invalid")
    assert _status(stats)[0] == "ERROR" and _status(stats)[1].startswith("every detection array of the last 1")


def test_without_images_detections_alone_are_healthy() -> None:
    """use_images false: detection arrays are the frames, so no "detections arrive but no images"; the key says
    the mode. The other rules stay (every array rejected is still ERROR)."""
    stats = _streaming("detections")
    values = diagnostic_values(stats, SyncCounters(), NOW, live_tracks=2, output_lag=0, waiting_frames=0,
                               calibrated=True, qos_incompatible=0, tracks_publishers=1, use_images=False)
    assert values["use_images"] is False and _values(stats)["use_images"] is True
    assert status(values, NodeSettings(), stats) == ("OK", "tracking")
    assert _status(stats)[1].startswith("detections arrive but no images")  # with images it is an error
    for _ in range(3):
        stats.detections.add("detections message rejected: Detection2DArray: truncated")
    assert status(values, NodeSettings(), stats)[0] == "ERROR"
