"""What a playback reports (:mod:`stmot_ros.replay.report`): the summary table and its totals, the JSON, and
the progress bar's real-time factor. No ROS."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from stmot_ros.replay.report import PlayReport, Progress

IMG, DET = "sensor_msgs/msg/Image", "vision_msgs/msg/Detection2DArray"


def report(**kwargs: object) -> PlayReport:
    types = {"/camera/image_raw": IMG, "/detections": DET, "/tracks": DET}
    published = {"/camera/image_raw": 30, "/detections": 29}
    return PlayReport(Path("bags/b"), published, types, **kwargs)  # type: ignore[arg-type]


def test_summary_is_a_table_per_topic_and_the_totals() -> None:
    r = report(recorded={"/tracks": 28}, record_path=Path("rec"), wall_s=2.0, bag_s=1.16, loops=1, frames=30,
               clock_published=7, skipped={"/thing": "unknown type"})
    lines = r.summary().splitlines()
    assert lines[0].split() == ["topic", "type", "published", "recorded"]
    assert [line.split() for line in lines[1:4]] == [["/camera/image_raw", IMG, "30", "-"],
                                                     ["/detections", DET, "29", "-"],
                                                     ["/tracks", DET, "0", "28"]]  # recorded, not published
    assert lines[1].index(" 30 ") + 3 == lines[0].index("published") + len("published")  # counts align right
    assert lines[4] == ("done: 59 messages in 2.00 s wall, 1.16 s of bag time, real-time factor 0.58, 1 pass(es), "
                        "30 lockstep frames, 7 /clock messages")
    assert lines[5:] == ["skipped /thing: unknown type", "recorded 28 messages into rec"]


def test_summary_of_an_interrupted_playback_without_extras() -> None:
    r = PlayReport(Path("b"), {"/x": 3}, {}, interrupted=True)
    lines = r.summary().splitlines()
    assert lines[1].split() == ["/x", "?", "3", "-"]  # type unknown
    assert lines[2] == "interrupted: 3 messages in 0.00 s wall, 0.00 s of bag time, real-time factor 0.00, 0 pass(es)"
    assert len(lines) == 3


def test_rtf_and_json() -> None:
    r = report(wall_s=0.5, bag_s=1.0, record_path=Path("rec"), frame_sent_ns={(1, 2): 3})
    assert r.rtf == pytest.approx(2.0) and report().rtf == 0.0
    data = json.loads(json.dumps(r.to_json()))
    assert data["published"] == {"/camera/image_raw": 30, "/detections": 29} and data["rtf"] == pytest.approx(2.0)
    assert data["record_path"] == "rec" and data["bag"] == "bags/b" and "frame_sent_ns" not in data
    assert set(data) == {"bag", "published", "types", "recorded", "record_path", "wall_s", "bag_s", "rtf", "loops",
                         "frames", "clock_published", "interrupted", "skipped", "complete", "incomplete_reason",
                         "frames_expected", "frames_played"}
    assert data["complete"] is True and data["incomplete_reason"] is None


def test_an_incomplete_playback_says_why_and_how_far_it_got() -> None:
    r = report(record_path=Path("rec"), recorded={"/tracks": 12}, frames_expected=30, frames_played=12,
               incomplete_reason="interrupted", interrupted=True)
    assert not r.complete and r.progress_text() == "12 of 30 frames"
    assert r.summary().splitlines()[-1] == "recorded 12 messages into rec, marked incomplete (interrupted)"
    data = r.to_json()
    assert (data["complete"], data["incomplete_reason"], data["frames_expected"], data["frames_played"]) == \
        (False, "interrupted", 30, 12)
    assert report().progress_text() == "59 messages"  # no frame topic: the messages published


def test_progress_shows_the_real_time_factor(capsys: pytest.CaptureFixture[str]) -> None:
    p = Progress(10, "bag")
    p.update(now_s=5.0, played_s=1.0, elapsed_s=0.5)
    assert p.bar.n == 1 and p.bar.postfix == "rtf 2.00"
    p.update(now_s=5.1, played_s=3.0, elapsed_s=0.6)  # within 0.25 s of the last: not refreshed
    assert p.bar.n == 2 and p.bar.postfix == "rtf 2.00"
    p.update(now_s=5.4, played_s=3.0, elapsed_s=1.0)
    assert p.bar.postfix == "rtf 3.00"
    p.restart()
    p.update(now_s=5.5, played_s=4.0, elapsed_s=1.0)  # a new pass shows it at once
    assert p.bar.postfix == "rtf 4.00"
    p.close()
    assert "bag" in capsys.readouterr().err
