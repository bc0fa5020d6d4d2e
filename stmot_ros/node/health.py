"""The node's /diagnostics: the values it reports and the rules that set its level and message (no ROS imports).

:func:`diagnostic_values` gathers the keys (each documented in docs/node.md); :func:`status` applies the health
rules to them and to what the last frames and messages did (:class:`~stmot_ros.node.stats.NodeStats`: the
images, detection arrays and calibrations of the last :data:`~stmot_ros.node.stats.HEALTH_WINDOW`), in this
order of precedence:

1. another node publishing the node's tracks topic (the node started twice): ERROR, naming them;
2. peers with incompatible QoS: WARN (ERROR if the rules below say so), naming topic and peer, first;
3. no input at all: OK while waiting for the first frame, WARN once frames came;
4. images without detections or detections without images (one arriving for half a second and none of the
   other in the rate window): ERROR, saying which topic to check (not when the node runs without images:
   detection arrays are then its frames);
5. every recent image, or every recent detection array, rejected: ERROR with the reason;
6. WARN, each that applies: overloaded (the frames' processing time above the source's frame period, or frames
   dropped for waiting too long), with the figures; processing p99 above ``max_processing_ms``; some recent
   images or arrays rejected; unpaired messages (lost to overload, or stamps that differ); calibration asked
   for but not applied (or with an extrapolated pose) on recent frames, naming what is missing;
7. otherwise OK, "tracking".
"""
from __future__ import annotations

import math
from collections.abc import Sequence

from stmot_ros.node.params import NodeSettings
from stmot_ros.node.stats import NodeStats, RecentOutcomes
from stmot_ros.node.sync import SyncCounters


def diagnostic_values(stats: NodeStats, pairing: SyncCounters, now: float, *, live_tracks: int, output_lag: int,
                      waiting_frames: int, calibrated: bool, qos_incompatible: int, tracks_publishers: int,
                      odom_silent_s: float = math.inf, use_images: bool = True) -> dict[str, object]:
    """The key/value pairs of the node's DiagnosticStatus (``now``: monotonic s, for the input rates;
    ``odom_silent_s``: seconds since the last odometry, inf when none came; ``use_images``: whether the node
    subscribes to images)."""
    values: dict[str, object] = {f"rate_{k}_hz": m.rate(now) for k, m in sorted(stats.rates.items())}
    period = stats.period.seconds()
    recent = stats.recent_processing_ms()
    values.update(use_images=use_images, frames=stats.frames, live_tracks=live_tracks,
                  processing_p50_ms=stats.processing_ms.p(50), processing_p99_ms=stats.processing_ms.p(99),
                  latency_p50_ms=stats.latency_ms.p(50), latency_p99_ms=stats.latency_ms.p(99),
                  recent_processing_ms=math.nan if recent is None else recent,
                  frame_period_ms=math.nan if period is None else 1000.0 * period,
                  unpaired_images=pairing.unpaired_images, unpaired_detections=pairing.unpaired_detections,
                  late=pairing.late, overflow=pairing.overflow, resets=stats.resets,
                  output_lag_frames=output_lag, early_flushes=stats.early_flushes,
                  odom_wait_timeouts=stats.odom_timeouts, first_inputs_wait_timeouts=stats.first_inputs_timeouts,
                  waiting_frames=waiting_frames, calibrated=calibrated,
                  uncalibrated_recent_frames=stats.calibration.failed, odom_silent_s=odom_silent_s,
                  rejected_recent_images=stats.images.failed,
                  rejected_recent_detections=stats.detections.failed,
                  runtime_changes=stats.runtime_changes, runtime_changes_refused=stats.runtime_changes_refused)
    values.update({f"dropped_{k}": v for k, v in sorted(stats.dropped.items())})
    values["qos_incompatible"] = qos_incompatible
    values["tracks_publishers"] = tracks_publishers
    return values


def status(values: dict[str, object], settings: NodeSettings, stats: NodeStats, qos_lines: Sequence[str] = (),
           duplicate: str | None = None, calibration_missing: str | None = None) -> tuple[str, str]:
    """(level OK/WARN/ERROR, message) of the node from its ``values`` (``use_images`` among them: True when
    absent) and ``stats``, the lines naming peers with incompatible QoS, the line naming the publishers of its
    tracks topic when there are several, and what calibration lacks before any frame (``calibration_missing``,
    e.g. "no camera_info")."""
    level, message = _input_health(values, settings, stats, calibration_missing)
    if qos_lines:  # first, as the likely cause of what else is wrong
        message = "; ".join(qos_lines) + ("" if level == "OK" else f"; {message}")
        level = "ERROR" if level == "ERROR" else "WARN"
    if duplicate is not None:
        message, level = duplicate + ("" if level == "OK" else f"; {message}"), "ERROR"
    return level, message


MESSAGE_KINDS = (("image", "images"), ("detection array", "detections"))


def _input_health(v: dict[str, object], settings: NodeSettings, stats: NodeStats,
                  calibration_missing: str | None) -> tuple[str, str]:
    rates = {k: float(x) for k, x in v.items() if k.startswith("rate_")}  # type: ignore[arg-type]
    outcomes = {what: getattr(stats, attr) for what, attr in MESSAGE_KINDS}
    errors = [f"every {what} of the last {len(o)} rejected: {o.last_problem}"
              for what, o in outcomes.items() if len(o) and o.failed == len(o)]
    if not any(rates.values()):
        if errors:  # the input stopped, and what came last was all rejected: that stays the news
            return "ERROR", "; ".join(errors) + "; no input since"
        return ("WARN", "no input") if stats.frames else ("OK", "waiting for input")
    # one kind missing: none of it in the rate window while the other has come for MISSING_AFTER_S (right after
    # start-up, or when the node reads one queue ahead of the other, the second kind may be a few frames late)
    if _arriving(stats, "image") and not _received(stats, "detections"):
        return "ERROR", "images arrive but no detections: check the detections topic"
    if v.get("use_images", True) and _arriving(stats, "detections") and not _received(stats, "image"):
        return "ERROR", "detections arrive but no images: check the image topic and image_transport"
    if errors:
        return "ERROR", "; ".join(errors)
    problems = []
    overloaded = _overload(stats, settings)
    p99 = float(v["processing_p99_ms"])  # type: ignore[arg-type]
    if overloaded:
        problems.append(overloaded)
    elif p99 > settings.max_processing_ms:
        problems.append(f"processing p99 {p99:.1f} ms > {settings.max_processing_ms} ms")
    problems += [f"{o.failed} of the last {len(o)} {what}s rejected: {o.last_problem}"
                 for what, o in outcomes.items() if o.failed]
    unpaired = int(v["unpaired_images"]) + int(v["unpaired_detections"])  # type: ignore[call-overload]
    if unpaired:
        # a node that falls behind loses messages in the middleware's queues, and frames let go for overload
        # leave their other half unpaired: that, not the stamps, is then the likely cause
        problems.append(f"{unpaired} unpaired message(s): " + (
            "messages lost while the node is overloaded" if overloaded else
            "stamps of image and detections differ (raise sync_slop?)"))
    if settings.calibrate:
        calibration = _calibration(stats.calibration, calibration_missing)
        if calibration:
            problems.append(calibration)
    return ("WARN", "; ".join(problems)) if problems else ("OK", "tracking")


MISSING_AFTER_S = 0.5
"""Seconds one input must have been arriving before the other's absence is an ERROR."""


def _arriving(stats: NodeStats, topic: str) -> bool:
    """Whether ``topic``'s messages have come for at least :data:`MISSING_AFTER_S` within the rate window."""
    meter = stats.rates.get(topic)
    return meter is not None and meter.covered >= MISSING_AFTER_S


def _received(stats: NodeStats, topic: str) -> int:
    """How many messages of ``topic`` the rate window holds (0 when none ever came)."""
    meter = stats.rates.get(topic)
    return 0 if meter is None else meter.recent


def _overload(stats: NodeStats, settings: NodeSettings) -> str | None:
    """The overload WARN: the recent frames' median processing time above the source's frame period, or recent
    frames dropped for waiting too long; None when neither."""
    period, recent, drops = stats.period.seconds(), stats.recent_processing_ms(), stats.recent_overload_drops
    slow = period is not None and recent is not None and recent > 1000.0 * period
    if not (slow or drops):
        return None
    text = "overloaded: processing " + ("unknown (no frame processed)" if recent is None else
                                        f"{recent:.1f} ms per frame")
    if period is not None:
        text += f" against a frame period of {1000.0 * period:.1f} ms"
    if drops:
        text += (f"; {drops} of the last {len(stats.recent_frames)} frames dropped unprocessed to keep latency "
                 f"bounded (they waited over max_queue_delay {settings.max_queue_delay} s)")
    return text


def _calibration(recent: RecentOutcomes, missing: str | None) -> str | None:
    """The calibration WARN from the recent frames' outcomes, or from what is missing before any frame."""
    if not len(recent):
        return None if missing is None else f"calibration off ({missing})"
    problem = recent.last_problem
    if problem is None:
        return None
    what = "degraded" if problem.startswith("pose extrapolated") else "not applied"
    return f"calibration asked for but {what} on {recent.failed} of the last {len(recent)} frames: {problem}"
