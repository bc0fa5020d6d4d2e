"""The node's /diagnostics: the values it reports and the rules that set its level and message (no ROS imports).

:func:`diagnostic_values` gathers the keys (each documented in docs/node.md); :func:`status` applies the health
rules to them, in this order of precedence:

1. another node publishing the node's tracks topic (the node started twice): ERROR, naming them;
2. peers with incompatible QoS: WARN (ERROR if the rules below say so), naming topic and peer, first;
3. no input at all: OK while waiting for the first frame, WARN once frames came;
4. images without detections or detections without images: ERROR, saying which topic to check;
5. processing p99 above ``max_processing_ms``, unpaired messages, calibration off although asked for: WARN;
6. otherwise OK, "tracking".
"""
from __future__ import annotations

from collections.abc import Sequence

from stmot_ros.node.params import NodeSettings
from stmot_ros.node.stats import NodeStats
from stmot_ros.node.sync import SyncCounters


def diagnostic_values(stats: NodeStats, pairing: SyncCounters, now: float, *, live_tracks: int, output_lag: int,
                      waiting_frames: int, calibrated: bool, qos_incompatible: int,
                      tracks_publishers: int) -> dict[str, object]:
    """The key/value pairs of the node's DiagnosticStatus (``now``: monotonic s, for the input rates)."""
    values: dict[str, object] = {f"rate_{k}_hz": m.rate(now) for k, m in sorted(stats.rates.items())}
    values.update(frames=stats.frames, live_tracks=live_tracks,
                  processing_p50_ms=stats.processing_ms.p(50), processing_p99_ms=stats.processing_ms.p(99),
                  latency_p50_ms=stats.latency_ms.p(50), latency_p99_ms=stats.latency_ms.p(99),
                  unpaired_images=pairing.unpaired_images, unpaired_detections=pairing.unpaired_detections,
                  late=pairing.late, overflow=pairing.overflow, resets=stats.resets,
                  output_lag_frames=output_lag, early_flushes=stats.early_flushes,
                  odom_wait_timeouts=stats.odom_timeouts, first_inputs_wait_timeouts=stats.first_inputs_timeouts,
                  waiting_frames=waiting_frames, calibrated=calibrated)
    values.update({f"dropped_{k}": v for k, v in sorted(stats.dropped.items())})
    values["qos_incompatible"] = qos_incompatible
    values["tracks_publishers"] = tracks_publishers
    return values


def status(values: dict[str, object], settings: NodeSettings, frames: int, qos_lines: Sequence[str] = (),
           duplicate: str | None = None) -> tuple[str, str]:
    """(level OK/WARN/ERROR, message) of the node from its ``values``, the lines naming peers with incompatible
    QoS and the line naming the publishers of its tracks topic when there are several."""
    level, message = _input_health(values, settings, frames)
    if qos_lines:  # first, as the likely cause of what else is wrong
        message = "; ".join(qos_lines) + ("" if level == "OK" else f"; {message}")
        level = "ERROR" if level == "ERROR" else "WARN"
    if duplicate is not None:
        message, level = duplicate + ("" if level == "OK" else f"; {message}"), "ERROR"
    return level, message


def _input_health(v: dict[str, object], settings: NodeSettings, frames: int) -> tuple[str, str]:
    rates = {k: float(x) for k, x in v.items() if k.startswith("rate_")}  # type: ignore[arg-type]
    if not any(rates.values()):
        return ("WARN", "no input") if frames else ("OK", "waiting for input")
    if rates.get("rate_image_hz", 0.0) > 0 and not rates.get("rate_detections_hz"):
        return "ERROR", "images arrive but no detections: check the detections topic"
    if rates.get("rate_detections_hz", 0.0) > 0 and not rates.get("rate_image_hz"):
        return "ERROR", "detections arrive but no images: check the image topic and image_transport"
    problems = []
    p99 = float(v["processing_p99_ms"])  # type: ignore[arg-type]
    if p99 > settings.max_processing_ms:
        problems.append(f"processing p99 {p99:.1f} ms > {settings.max_processing_ms} ms")
    unpaired = int(v["unpaired_images"]) + int(v["unpaired_detections"])  # type: ignore[call-overload]
    if unpaired:
        problems.append(f"{unpaired} unpaired message(s): stamps of image and detections differ "
                        "(raise sync_slop?)")
    if not v["calibrated"] and settings.calibrate:
        problems.append("calibration off (no camera_info or odometry)")
    return ("WARN", "; ".join(problems)) if problems else ("OK", "tracking")
