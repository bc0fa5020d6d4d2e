"""``stmot replay`` over real DDS: each test runs the player and helper nodes as processes of their own on a
ROS domain of its own (localhost only), with bounded waits and no fixed sleeps."""
from __future__ import annotations

import hashlib
import json
import re
import time
import signal
from pathlib import Path

import pytest

from stmot_ros.replay import PlayOptions, play
from stmot_ros.replay.graph import PING_TIMEOUT_S
from test.replay.bags import DETS, IMAGE, T0, TF_STAND_IN, TF_STATIC, BagInfo
from test.replay.helpers import counter_args, node, replay
from test.ros_env import DomainClaim, rclpy_context, ros_domain  # noqa: F401

IMG_T, DET_T = "sensor_msgs/msg/Image", "vision_msgs/msg/Detection2DArray"
GONE = "stmot replay: error: the publisher of /tracks (node /replay_test_echo) is gone after frame "


def recording(path: Path) -> dict[str, str]:
    """The custom_data of a recorded bag (read from the bag, which must be readable)."""
    from stmot_ros.bags.info import bag_info

    return bag_info(path).custom_data


def wait_stderr(proc, text: str, timeout: float = 60.0) -> None:  # type: ignore[no-untyped-def]
    """Until ``text`` appears on the stderr of ``proc`` (which must still run)."""
    deadline = time.monotonic() + timeout
    while text not in proc.stderr:
        assert time.monotonic() < deadline and proc.popen.poll() is None, proc.stderr
        time.sleep(0.02)


def sha(b: bytes) -> str:
    return hashlib.sha256(b).hexdigest()


def same_bytes(received: list[str], sent: list[bytes]) -> bool:
    """Whether the received payloads (SHA-256) are the sent ones, in order. Between processes, Fast DDS pads a
    serialized payload with zeros to a multiple of 4 bytes (the CDR alignment of RTPS payloads), so a message
    of 467 bytes arrives as 468: the bytes sent, then the padding."""
    return len(received) == len(sent) and all(
        r in (sha(p), sha(p + bytes(-len(p) % 4))) for r, p in zip(received, sent))


def test_rate0_delivers_every_message_in_order_with_identical_bytes(bag30: BagInfo, domain: DomainClaim,
                                                                    tmp_path: Path) -> None:
    env = domain.env()
    # the image topic was recorded best effort: at --rate 0 it is played reliable, so a reliable subscriber
    # matches it and nothing is lost
    topics = {IMAGE: IMG_T, DETS: DET_T, TF_STATIC: f"{TF_STAND_IN}:transient_local"}
    expect = {IMAGE: 30, DETS: 30, TF_STATIC: 1}
    sub = node("counter", counter_args(topics, expect), env)
    try:
        summary = tmp_path / "summary.json"
        player = replay([str(bag30.path), "--rate", "0", "--wait-for-subscribers", "1",
                         "--summary-json", str(summary)], env)
        assert player.finish() == 0, player.stderr
        assert sub.finish() == 0, sub.stderr
    finally:
        sub.stop()
    got = sub.json_line()
    for topic, payloads in bag30.payloads.items():
        assert same_bytes(got[topic]["sha"], payloads), f"{topic}: payloads differ or out of order"
    report = json.loads(summary.read_text())
    assert report["published"] == {IMAGE: 30, DETS: 30, TF_STATIC: 1}
    assert report["interrupted"] is False and report["loops"] == 1
    assert "XMLPARSER" not in player.stderr + "\n".join(player.lines)  # the SHM profile loaded cleanly


def test_wait_for_subscribers_skips_topics_nobody_subscribes_to_and_says_what_it_waits_for(
        bag30: BagInfo, domain: DomainClaim) -> None:
    """Only the detections have a subscriber (as /ground_truth has none beside a tracker): the player waits for
    that one, not for the image and /tf_static, and after a second without any it says what it waits for."""
    env = domain.env()
    player = replay([str(bag30.path), "--rate", "0", "--wait-for-subscribers", "1", "-q"], env)
    sub = None
    try:
        deadline = time.monotonic() + 30
        while "waiting for a subscriber of any of" not in player.stderr:
            assert time.monotonic() < deadline and player.popen.poll() is None, player.stderr
            time.sleep(0.02)
        sub = node("counter", counter_args({DETS: DET_T}, {DETS: 30}), env)
        assert player.finish() == 0, player.stderr
        assert sub.finish() == 0, sub.stderr
    finally:
        if sub is not None:
            sub.stop()
    assert len(sub.json_line()[DETS]["sha"]) == 30
    assert player.stderr.count("waiting for") == 1, player.stderr


def test_rate1_keeps_the_recorded_pace(bag30: BagInfo, domain: DomainClaim, tmp_path: Path) -> None:
    """--rate 1 over DDS: every reliable message arrives, in order, and the playback takes at least the bag's
    29 gaps of 40 ms (--rate 0 delivers 30 messages in a few ms; a stall of the machine can only make it
    slower). The exact gaps are shown on a fake clock (test_pacing.py): a real subscriber's arrival times bunch
    whenever the machine stalls it."""
    env = domain.env()
    sub = node("counter", counter_args({IMAGE: f"{IMG_T}:best_effort", DETS: DET_T}, {IMAGE: 30, DETS: 30}), env)
    summary = tmp_path / "summary.json"
    try:
        player = replay([str(bag30.path), "--rate", "1", "--wait-for-subscribers", "1", "--topics", IMAGE, DETS,
                         "--summary-json", str(summary)], env)
        assert player.finish() == 0, player.stderr
        assert sub.finish() == 0, sub.stderr
    finally:
        sub.stop()
    got = sub.json_line()
    assert len(got[DETS]["t"]) == 30  # reliable: all of them
    assert [tuple(s) for s in got[DETS]["stamp"]] == bag30.stamps  # in order
    report = json.loads(summary.read_text())
    assert report["bag_s"] == pytest.approx(29 / bag30.hz, rel=0.01)
    assert report["wall_s"] >= 0.95 * report["bag_s"] and report["rtf"] <= 1.05, report


def test_rate_2_plays_every_message_and_never_runs_ahead_of_twice_the_pace(bag30: BagInfo, domain: DomainClaim,
                                                                           tmp_path: Path) -> None:
    """A real playback at --rate 2 over DDS: every message arrives, the progress bar shows a real-time factor
    above 1, and the player takes at least half the bag's time (a stall can only make it slower).
    That the gaps are exactly halved is shown on a fake clock (test_pacing.py), not here: the arrival times of
    a real subscriber bunch whenever the machine stalls it."""
    env = domain.env()
    sub = node("counter", counter_args({DETS: DET_T}, {DETS: 30}), env)
    summary = tmp_path / "summary.json"
    try:
        player = replay([str(bag30.path), "--rate", "2", "--wait-for-subscribers", "1", "--wait-topics", DETS,
                         "--progress", "--summary-json", str(summary)], env)
        assert player.finish() == 0, player.stderr
        shown = [float(x) for x in re.findall(r"rtf (\d+\.\d+)", player.stderr)]
        # faster than the recorded pace (rate 1 would show 1.0 at best), by no more than twice it; a stall of
        # the machine of up to about 0.5 s still leaves the factor above 1
        assert shown and 1.0 < shown[-1] < 2.2, player.stderr
        assert sub.finish() == 0, sub.stderr
    finally:
        sub.stop()
    assert len(sub.json_line()[DETS]["t"]) == 30
    report = json.loads(summary.read_text())
    assert report["bag_s"] == pytest.approx(29 / bag30.hz, rel=0.01)
    assert report["wall_s"] >= 0.95 * report["bag_s"] / 2 and report["rtf"] <= 2.1, report


def test_remap_and_topics(bag30: BagInfo, domain: DomainClaim, tmp_path: Path) -> None:
    env = domain.env()
    sub = node("counter", counter_args({"/dets2": DET_T}, {"/dets2": 30}), env)
    try:
        summary = tmp_path / "summary.json"
        player = replay([str(bag30.path), "--rate", "0", "--topics", DETS, "--remap", f"{DETS}:=/dets2",
                         "--wait-for-subscribers", "1", "--summary-json", str(summary)], env)
        assert player.finish() == 0, player.stderr
        assert sub.finish() == 0, sub.stderr
    finally:
        sub.stop()
    assert same_bytes(sub.json_line()["/dets2"]["sha"], bag30.payloads[DETS])
    report = json.loads(summary.read_text())
    assert report["published"] == {"/dets2": 30}  # nothing else was published
    assert report["types"] == {"/dets2": DET_T}


def test_clock_carries_the_bag_time(bag30: BagInfo, domain: DomainClaim) -> None:
    env = domain.env()
    # the counter ends on /clock itself: waiting for all 30 detections made the test hang whenever one of them
    # was lost to late discovery under load, which is not what this test is about
    sub = node("counter", counter_args({"/clock": "rosgraph_msgs/msg/Clock:best_effort", DETS: DET_T},
                                       {"/clock": 20}), env)
    try:
        player = replay([str(bag30.path), "--rate", "1", "--clock", "50", "--wait-for-subscribers", "1",
                         "--wait-topics", DETS, "/clock"], env)
        assert player.finish() == 0, player.stderr
        assert sub.finish() == 0, sub.stderr
    finally:
        sub.stop()
    clock = [s[0] * 10**9 + s[1] for s in sub.json_line()["/clock"]["stamp"]]  # Clock = one Time, at offset 4
    assert len(clock) >= 20  # ~58 ticks at 50 Hz over 1.16 s; some may be dropped (best effort)
    assert clock == sorted(clock)
    assert T0 <= clock[0] and clock[-1] <= T0 + 1_300_000_000


def test_tf_static_reaches_a_late_subscriber(bag100: BagInfo, domain: DomainClaim) -> None:
    """/tf_static is published once, at the start; a subscriber that joins later still gets it."""
    env = domain.env()
    early = node("counter", counter_args({DETS: DET_T}, {DETS: 10**6}, print_each=True), env)
    player = replay([str(bag100.path), "--rate", "1", "--loop", "--wait-for-subscribers", "1",
                     "--wait-topics", DETS], env)
    late = None
    try:
        early.wait_line(f"msg {DETS} 5")  # /tf_static went out before these
        late = node("counter", counter_args({TF_STATIC: f"{TF_STAND_IN}:transient_local"}, {TF_STATIC: 1}), env)
        assert late.finish() == 0, late.stderr
        assert same_bytes(late.json_line()[TF_STATIC]["sha"], bag100.payloads[TF_STATIC])
        player.signal(signal.SIGINT)
        assert player.finish() == 0, player.stderr  # the user's stop: exit 0, saying how far it got
        assert "stmot replay: interrupted by SIGINT after " in player.stderr and "Traceback" not in player.stderr
    finally:
        for p in (early, player, late):
            if p is not None:
                p.stop()


def test_lockstep_waits_for_each_frame_output(bag30: BagInfo, domain: DomainClaim, tmp_path: Path) -> None:
    """The echo node answers a frame once it has its image and detections, keeps only the newest input per topic
    (depth 1) and takes 30 ms per frame: unless the player waits for each frame's /tracks before the next frame,
    inputs are overwritten in its queues and lost."""
    env = domain.env()
    echo = node("echo", ["--sync", "--depth", "1", "--delay", "0.03"], env)
    try:
        summary = tmp_path / "summary.json"
        player = replay([str(bag30.path), "--rate", "0", "--lockstep", "--wait-for-subscribers", "1",
                         "--wait-topics", IMAGE, DETS, "--summary-json", str(summary), "--record",
                         str(tmp_path / "rec")], env)
        assert player.finish() == 0, player.stderr
        report = json.loads(summary.read_text())
        echo.signal(signal.SIGTERM)
        assert echo.finish() == 0, echo.stderr
    finally:
        echo.stop()
    counts = echo.json_line()
    assert counts["detections"] == 30 and counts["images"] == 30  # no message lost
    assert [tuple(s) for s in counts["stamps"]] == bag30.stamps   # every frame, in order
    assert report["frames"] == 30 and report["published"][DETS] == 30
    assert (report["complete"], report["frames_expected"], report["frames_played"]) == (True, 30, 30)
    assert recording(tmp_path / "rec")["stmot.complete"] == "true"  # a finished playback: a complete recording


def test_lockstep_timeout_names_the_stamp_and_topics(bag30: BagInfo, domain: DomainClaim) -> None:
    env = domain.env()
    sub = node("counter", counter_args({DETS: DET_T}, {DETS: 10**6}), env)  # takes input, never answers
    try:
        player = replay([str(bag30.path), "--rate", "0", "--lockstep", "--lockstep-output", "/nobody",
                         "--lockstep-output-type", DET_T, "--lockstep-timeout", "1", "--wait-for-subscribers", "1",
                         "--wait-topics", DETS], env)
        assert player.finish() == 2
    finally:
        sub.stop()
    err = player.stderr
    assert "lockstep" in err and "/nobody" in err and f"{T0 // 10**9}.000000000" in err
    assert "frame 1 of 30" in err and IMAGE in err, err


def test_wait_for_subscribers_times_out_naming_the_topic(bag30: BagInfo, domain: DomainClaim) -> None:
    player = replay([str(bag30.path), "--wait-for-subscribers", "1", "--wait-topics", DETS, "--wait-timeout", "1"],
                    domain.env())
    assert player.finish() == 2
    assert f"{DETS} has 0" in player.stderr and "1 subscriber" in player.stderr, player.stderr


def test_start_offset_loop_and_clock_in_process(bag30: BagInfo, ros_domain: DomainClaim) -> None:  # noqa: F811
    """In this process (no subscribers, so nothing to wait for): what is published, per topic and pass."""
    r = play(bag30.path, PlayOptions(rate=0, start_offset=0.5, shm_profile=False))
    # frames k >= 13 (k * 40 ms >= 500 ms); /tf_static is at 0 s
    assert r.published == {IMAGE: 17, DETS: 17, TF_STATIC: 0} and r.loops == 1 and not r.interrupted
    assert r.bag_s == pytest.approx(16 * 0.04 + 0.001)
    r = play(bag30.path, PlayOptions(rate=0, loop=True, max_loops=2, clock_hz=10, shm_profile=False))
    assert r.published == {IMAGE: 60, DETS: 60, TF_STATIC: 2} and r.loops == 2
    assert r.clock_published == 2 * 60  # rate 0: one /clock per distinct log time (/tf_static shares frame 0's)
    assert "real-time factor" in r.summary() and r.rtf > 0


def test_play_from_the_callers_node(bag30: BagInfo, ros_domain: DomainClaim) -> None:  # noqa: F811
    import rclpy

    with rclpy_context(ros_domain.domain_id) as ctx:
        host = rclpy.create_node("host", context=ctx)
        r = play(bag30.path, PlayOptions(rate=0, topics=(DETS,), clock_hz=5, shm_profile=False), node=host)
        assert r.published == {DETS: 30} and r.clock_published == 30
        # the player removed what it created; the node lives on
        assert {p.topic_name for p in host.publishers} == {"/parameter_events"}
        assert host.get_name() == "host"
        host.destroy_node()


def test_a_stop_ends_the_playback_as_interrupted(bag100: BagInfo, ros_domain: DomainClaim) -> None:  # noqa: F811
    """Set before the start, nothing is played; set by the third message received (here a subscription of the
    caller's node), the pass ends there, and the report says so."""
    import threading

    import rclpy
    from vision_msgs.msg import Detection2DArray

    stop = threading.Event()
    stop.set()
    r = play(bag100.path, PlayOptions(rate=0, shm_profile=False), stop=stop)
    assert r.interrupted and r.loops == 0 and sum(r.published.values()) == 0 and r.frames == 0
    with rclpy_context(ros_domain.domain_id) as ctx:
        host = rclpy.create_node("host", context=ctx)
        stop, got = threading.Event(), []

        def on_detections(raw: bytes) -> None:
            got.append(raw)
            if len(got) >= 3:
                stop.set()

        host.create_subscription(Detection2DArray, DETS, on_detections, 10, raw=True)
        r = play(bag100.path, PlayOptions(rate=0.5, loop=True, topics=(DETS,), wait_for_subscribers=1,
                                          shm_profile=False), node=host, stop=stop)
        host.destroy_node()
    assert r.interrupted and r.loops == 0 and 3 <= r.published[DETS] < 100 and r.bag_s > 0
    assert "interrupted:" in r.summary()


# -- a failed playback says so, and its recording is marked incomplete ------------------------------------------
@pytest.mark.parametrize("how", ["exits", "killed"])
def test_lockstep_names_the_output_node_that_is_gone(bag100: BagInfo, domain: DomainClaim, tmp_path: Path,
                                                     how: str) -> None:
    """The node answering the frames ends after 10 of 100 frames: it exits (SIGTERM: it leaves the graph) or is
    killed (SIGKILL: it stays in the graph until its DDS lease expires, and answers nothing). The player stops
    with one line naming the topic, the node and the frame, well before its (here 60 s) lockstep timeout, and
    the recording is kept, marked incomplete."""
    env = domain.env()
    echo = node("echo", ["--delay", "0.05"], env)  # 50 ms per frame: 100 frames take 5 s at least
    rec = tmp_path / "rec"
    try:
        player = replay([str(bag100.path), "--rate", "0", "--lockstep", "--lockstep-timeout", "60", "--record",
                         str(rec), "-q"], env)
        echo.wait_line("echo 10")
        if how == "exits":
            echo.signal(signal.SIGTERM)
        else:
            echo.popen.kill()
        assert player.finish() == 2, player.stderr
    finally:
        echo.stop()
        player.stop()
    err = player.stderr
    assert "Traceback" not in err, err
    line = next(x for x in err.splitlines() if x.startswith(GONE))
    why = ("it left the ROS graph" if how == "exits"
               else f"and no answer to a parameter request within {PING_TIMEOUT_S:g} s")
    assert " of 100 (" in line and why in line, line
    assert f"; the recording {rec} is kept, marked incomplete (" in line and "within 60.0 s" not in err, line
    custom = recording(rec)
    assert custom["stmot.complete"] == "false" and "(node /replay_test_echo) is gone" in custom[
        "stmot.incomplete_reason"], custom
    assert custom["stmot.frames_expected"] == "100" and 5 <= int(custom["stmot.frames_played"]) < 100, custom


def test_a_recording_at_the_recorded_rate_names_a_killed_node(bag100: BagInfo, domain: DomainClaim,
                                                              tmp_path: Path) -> None:
    """Without lockstep, the producer of the recorded /tracks is watched too: killed after 10 frames, it sends no
    more and answers nothing, and the playback ends in error with the recording marked incomplete."""
    env = domain.env()
    echo = node("echo", [], env)
    rec = tmp_path / "rec"
    try:
        player = replay([str(bag100.path), "--rate", "1", "--record", str(rec), "-q"], env)
        echo.wait_line("echo 10")
        echo.popen.kill()
        assert player.finish() == 2, player.stderr
    finally:
        echo.stop()
        player.stop()
    err = player.stderr
    assert GONE in err and "Traceback" not in err, err
    custom = recording(rec)
    assert custom["stmot.complete"] == "false" and "is gone" in custom["stmot.incomplete_reason"], custom


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_mid_playback_exits_0_and_keeps_the_recording_marked_incomplete(
        bag100: BagInfo, domain: DomainClaim, tmp_path: Path, sig: signal.Signals) -> None:
    env = domain.env()
    echo = node("echo", ["--delay", "0.05"], env)
    rec, summary = tmp_path / "rec", tmp_path / "summary.json"
    try:
        player = replay([str(bag100.path), "--rate", "0", "--lockstep", "--record", str(rec), "--summary-json",
                         str(summary)], env)
        echo.wait_line("echo 10")
        player.signal(sig)
        assert player.finish() == 0, player.stderr
    finally:
        echo.stop()
        player.stop()
    err = player.stderr
    assert "Traceback" not in err, err
    assert re.search(rf"stmot replay: interrupted by {sig.name} after \d+ of 100 frames; the recording {rec} is "
                     r"kept, marked incomplete", err), err
    report = json.loads(summary.read_text())
    assert report["interrupted"] and not report["complete"] and report["incomplete_reason"] == "interrupted"
    custom = recording(rec)
    assert (custom["stmot.complete"], custom["stmot.incomplete_reason"], custom["stmot.frames_expected"]) == \
        ("false", "interrupted", "100")
    assert int(custom["stmot.frames_played"]) == report["frames_played"] >= 5


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_while_waiting_for_the_node_exits_0(bag30: BagInfo, domain: DomainClaim, tmp_path: Path,
                                                      sig: signal.Signals) -> None:
    """Start-up: no node yet, the player waits for one (discovery). A signal ends it at once, exit 0, no
    traceback; the recording had not begun (no publisher of /tracks to learn its type from), so there is none,
    and no hidden partial folder either."""
    rec = tmp_path / "rec"
    player = replay([str(bag30.path), "--lockstep", "--record", str(rec)], domain.env())
    try:
        wait_stderr(player, "waiting for a node publishing /tracks")
        player.signal(sig)
        assert player.finish() == 0, player.stderr
    finally:
        player.stop()
    err = player.stderr
    assert "Traceback" not in err and "error" not in err, err
    assert f"stmot replay: interrupted by {sig.name} after 0 of 30 frames; nothing was recorded" in err, err
    assert list(tmp_path.iterdir()) == []


def test_a_lockstep_timeout_marks_the_recording_incomplete(bag30: BagInfo, domain: DomainClaim,
                                                           tmp_path: Path) -> None:
    """Any error ends the playback with the recording kept and marked incomplete, with the error as the reason:
    here a consumer that takes the frames and never answers (lockstep timeout); what is recorded is the
    player's own /detections."""
    env = domain.env()
    sub = node("counter", counter_args({DETS: DET_T}, {DETS: 10**6}), env)
    rec = tmp_path / "rec"
    try:
        player = replay([str(bag30.path), "--rate", "0", "--lockstep", "--lockstep-output", "/nobody",
                         "--lockstep-output-type", DET_T, "--lockstep-timeout", "1", "--wait-for-subscribers", "1",
                         "--wait-topics", DETS, "--record", str(rec), "--record-topics", DETS], env)
        assert player.finish() == 2, player.stderr
    finally:
        sub.stop()
    assert f"; the recording {rec} is kept, marked incomplete (0 of 30 frames)" in player.stderr, player.stderr
    custom = recording(rec)
    assert custom["stmot.complete"] == "false" and custom["stmot.frames_played"] == "0", custom
    assert custom["stmot.incomplete_reason"].startswith("lockstep: no message with header stamp"), custom
