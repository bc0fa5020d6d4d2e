"""Recording with ``stmot replay --record`` and with :class:`Recorder`: the bags are complete rosbag2 v9 MCAP
bags that rosbags and the independent ``mcap`` / ``mcap_ros2`` readers decode, also when the recording is cut
short by SIGINT or an exception."""
from __future__ import annotations

import json
import signal
import time
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.rosbag2 import Reader

from msg_adapters.typestore import typestore
from stmot_ros.replay import Recorder, ReplayError
from test.replay.bags import DETS, BagInfo
from test.replay.helpers import node, replay
from test.ros_env import DomainClaim, rclpy_context, ros_domain, wait_for_subscriptions  # noqa: F401

DET_T = "vision_msgs/msg/Detection2DArray"


def read_rosbags(path: Path) -> dict[str, list[tuple[int, object]]]:
    """topic -> [(log time, deserialized message)] with rosbags and the project typestore."""
    ts, out = typestore(), {}
    with Reader(path) as r:
        for conn, t, raw in r.messages():
            out.setdefault(conn.topic, []).append((t, ts.deserialize_cdr(raw, conn.msgtype)))
    return out


def read_mcap(path: Path) -> dict[str, list[object]]:
    """topic -> [decoded message] with the mcap reader and the mcap_ros2 decoder (schemas from the file)."""
    out: dict[str, list[object]] = {}
    (mcap_file,) = path.glob("*.mcap")
    with mcap_file.open("rb") as f:
        for _schema, channel, _msg, decoded in make_reader(f, decoder_factories=[DecoderFactory()]) \
                .iter_decoded_messages():
            out.setdefault(channel.topic, []).append(decoded)
    return out


def no_partials(folder: Path) -> bool:
    return not list(folder.glob(".*.partial-*"))


def test_record_the_echo_node(bag30: BagInfo, domain: DomainClaim, tmp_path: Path) -> None:
    env = domain.env()
    echo = node("echo", [], env)
    out = tmp_path / "rec"
    try:
        summary = tmp_path / "summary.json"
        player = replay([str(bag30.path), "--rate", "0", "--wait-for-subscribers", "1", "--wait-topics", DETS,
                         "--record", str(out), "--record-topics", "/tracks", DETS, "--summary-json", str(summary)],
                        env)
        assert player.finish() == 0, player.stderr
    finally:
        echo.stop()
    assert no_partials(tmp_path)
    report = json.loads(summary.read_text())
    assert report["recorded"] == {"/tracks": 30, DETS: 30} and report["record_path"] == str(out)
    msgs = read_rosbags(out)
    assert {k: len(v) for k, v in msgs.items()} == {"/tracks": 30, DETS: 30}
    stamps = [(m.header.stamp.sec, m.header.stamp.nanosec) for _, m in msgs["/tracks"]]
    assert stamps == bag30.stamps
    assert [m.detections[0].id for _, m in msgs["/tracks"]] == [f"d{k}" for k in range(30)]
    log_times = [t for t, _ in msgs["/tracks"]]
    assert log_times == sorted(log_times) and abs(log_times[-1] / 1e9 - time.time()) < 600  # receive time
    decoded = read_mcap(out)
    assert len(decoded["/tracks"]) == 30 and len(decoded[DETS]) == 30
    assert decoded["/tracks"][7].detections[0].bbox.center.position.x == pytest.approx(17.0)
    assert decoded["/tracks"][7].header.stamp.nanosec == bag30.stamps[7][1]
    meta = yaml.safe_load((out / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    # the played bag has no frame clock (no custom_data, no camera_info): only where it came from
    assert meta["custom_data"] == {"stmot.log_time": "receive", "stmot.source_bag": str(bag30.path.resolve()),
                                   "stmot.complete": "true"}
    topics = {t["topic_metadata"]["name"]: t["topic_metadata"] for t in meta["topics_with_message_count"]}
    assert topics["/tracks"]["type"] == DET_T
    assert topics["/tracks"]["type_description_hash"].startswith("RIHS01_")
    (qos,) = topics["/tracks"]["offered_qos_profiles"]  # the echo node's publisher
    assert qos["reliability"] == "reliable" and qos["durability"] == "volatile"


def test_lockstep_record_with_header_log_time(bag30: BagInfo, domain: DomainClaim, tmp_path: Path) -> None:
    env = domain.env()
    echo = node("echo", [], env)
    out = tmp_path / "rec"
    try:
        player = replay([str(bag30.path), "--rate", "0", "--lockstep", "--record-idle", "0",
                         "--wait-for-subscribers", "1", "--wait-topics", DETS, "--record", str(out),
                         "--record-topics", "/tracks", "--record-log-time", "header"], env)
        assert player.finish() == 0, player.stderr
    finally:
        echo.stop()
    msgs = read_rosbags(out)["/tracks"]
    # lockstep: every output arrived before the player ended, even without an idle time
    assert [t for t, _ in msgs] == [s * 10**9 + ns for s, ns in bag30.stamps]
    assert "recorded 30 messages" in "\n".join(player.lines)


def test_sigint_midway_leaves_a_valid_bag(bag100: BagInfo, domain: DomainClaim, tmp_path: Path) -> None:
    env = domain.env()
    echo = node("echo", [], env)
    out = tmp_path / "rec"
    player = replay([str(bag100.path), "--rate", "1", "--wait-for-subscribers", "1", "--wait-topics", DETS,
                     "--record", str(out), "--record-topics", "/tracks"], env)
    try:
        echo.wait_line("echo 20")  # midway through the 100 frames (4 s at 25 Hz)
        player.signal(signal.SIGINT)
        assert player.finish() == 0, player.stderr  # a stop asked for is a clean exit
    finally:
        player.stop()
        echo.stop()
    assert "interrupted by SIGINT" in player.stderr and "marked incomplete" in player.stderr
    assert out.is_dir() and no_partials(tmp_path)
    msgs = read_rosbags(out)["/tracks"]
    assert 10 <= len(msgs) < 100  # 20 echoed before the signal; the last ones may still have been in flight
    assert [(m.header.stamp.sec, m.header.stamp.nanosec) for _, m in msgs] == bag100.stamps[:len(msgs)]
    decoded = read_mcap(out)["/tracks"]
    assert len(decoded) == len(msgs) and decoded[-1].detections[0].id == f"d{len(msgs) - 1}"
    meta = yaml.safe_load((out / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["message_count"] == len(msgs)
    assert meta["custom_data"]["stmot.complete"] == "false"  # the replay did not finish


def test_sigterm_also_closes_the_bag(bag100: BagInfo, domain: DomainClaim, tmp_path: Path) -> None:
    env = domain.env()
    echo = node("echo", [], env)
    out = tmp_path / "rec"
    player = replay([str(bag100.path), "--rate", "1", "--wait-for-subscribers", "1", "--wait-topics", DETS,
                     "--record", str(out), "--record-topics", "/tracks"], env)
    try:
        echo.wait_line("echo 5")
        player.signal(signal.SIGTERM)
        assert player.finish() == 0, player.stderr
    finally:
        player.stop()
        echo.stop()
    assert 1 <= len(read_mcap(out)["/tracks"]) < 100 and no_partials(tmp_path)


def test_an_existing_bag_is_replaced_only_with_overwrite(bag30: BagInfo, domain: DomainClaim,
                                                         tmp_path: Path) -> None:
    out = tmp_path / "rec"
    out.mkdir()
    (out / "metadata.yaml").write_text("old\n")
    args = [str(bag30.path), "--rate", "0", "--topics", DETS, "--record", str(out), "--record-topics", DETS,
            "--record-idle", "0.2"]
    player = replay(args, domain.env())
    assert player.finish() == 2
    assert str(out) in player.stderr and "--overwrite" in player.stderr
    assert (out / "metadata.yaml").read_text() == "old\n"
    player = replay([*args, "--overwrite"], domain.env())
    assert player.finish() == 0, player.stderr
    assert len(read_rosbags(out)[DETS]) == 30  # the player's own messages, recorded on its own node
    (out / "keep.txt").write_text("x")
    other = tmp_path / "notabag"
    other.mkdir()
    (other / "data.txt").write_text("x")
    player = replay([*args[:-4], "--record", str(other), "--record-topics", DETS, "--overwrite"], domain.env())
    assert player.finish() == 2 and "not a rosbag2 bag" in player.stderr
    assert (other / "data.txt").read_text() == "x"


def test_recorder_context_manager(ros_domain: DomainClaim, tmp_path: Path) -> None:  # noqa: F811
    import rclpy
    from std_msgs.msg import String

    out = tmp_path / "chatter"
    with rclpy_context(ros_domain.domain_id) as ctx:
        talker = rclpy.create_node("talker", context=ctx)
        pub = talker.create_publisher(String, "/chatter", 10)
        with pytest.raises(RuntimeError, match="cut short"):
            with Recorder(out, ["/chatter"], shm_profile=False, discovery_timeout=30) as rec:
                wait_for_subscriptions(pub, 1, node=talker)
                for i in range(5):
                    pub.publish(String(data=f"hello {i}"))
                deadline = time.monotonic() + 30
                while rec.counts["/chatter"] < 5 and time.monotonic() < deadline:
                    time.sleep(0.02)  # polls the count (the recorder spins its own node)
                raise RuntimeError("cut short")
        talker.destroy_node()
    assert rec.report is not None and rec.report.counts == {"/chatter": 5} and rec.report.interrupted
    msgs = read_rosbags(out)["/chatter"]
    assert [m.data for _, m in msgs] == [f"hello {i}" for i in range(5)]
    assert [m.data for m in read_mcap(out)["/chatter"]] == [f"hello {i}" for i in range(5)]
    assert no_partials(tmp_path)
    custom = yaml.safe_load((out / "metadata.yaml").read_text())["rosbag2_bagfile_information"]["custom_data"]
    assert (custom["stmot.complete"], custom["stmot.incomplete_reason"]) == ("false", "interrupted")
    assert not rec.report.complete and rec.report.to_json()["incomplete_reason"] == "interrupted"


def test_recorder_needs_a_publisher_or_a_type(ros_domain: DomainClaim, tmp_path: Path) -> None:  # noqa: F811
    with pytest.raises(ReplayError, match=r"/nobody.*within 0\.5 s"):
        with Recorder(tmp_path / "x", ["/nobody"], shm_profile=False, discovery_timeout=0.5):
            pass
    assert not (tmp_path / "x").exists() and no_partials(tmp_path)
    # with the type given it records (an empty, valid bag here)
    with Recorder(tmp_path / "y", ["/nobody"], types={"/nobody": "std_msgs/msg/String"}, shm_profile=False) as rec:
        pass
    assert rec.report.counts == {"/nobody": 0}
    with Reader(tmp_path / "y") as r:
        assert [c.msgtype for c in r.connections] == ["std_msgs/msg/String"]


def custom_data(bag: Path) -> dict[str, str]:
    return yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]["custom_data"]


def test_completion_is_marked(ros_domain: DomainClaim, tmp_path: Path) -> None:  # noqa: F811
    types = {"/nobody": "std_msgs/msg/String"}
    with Recorder(tmp_path / "done", ["/nobody"], types=types, shm_profile=False) as rec:
        pass
    assert custom_data(tmp_path / "done")["stmot.complete"] == "true" and rec.report.complete
    with Recorder(tmp_path / "cut", ["/nobody"], types=types, shm_profile=False) as rec:
        rec.mark_incomplete("the node went away", frames_expected=179, frames_played=108)
    custom = custom_data(tmp_path / "cut")
    assert {k: v for k, v in custom.items() if k != "stmot.log_time"} == {
        "stmot.complete": "false", "stmot.incomplete_reason": "the node went away",
        "stmot.frames_expected": "179", "stmot.frames_played": "108"}
    assert not rec.report.complete and rec.report.incomplete_reason == "the node went away"


def partial_count(folder: Path) -> int:
    """Messages that the hidden folder of a running recording holds on disk (its metadata.yaml, refreshed at
    each flush); 0 while there is none."""
    for meta in folder.glob(".*.partial-*/*/metadata.yaml"):
        try:
            return int(yaml.safe_load(meta.read_text())["rosbag2_bagfile_information"]["message_count"])
        except (OSError, TypeError, KeyError, yaml.YAMLError):
            return 0
    return 0


def test_kill_9_leaves_a_recording_that_reindex_recovers(bag100: BagInfo, domain: DomainClaim,
                                                          tmp_path: Path) -> None:
    """SIGKILL of ``stmot replay --record`` mid-stream: the hidden folder holds every message flushed (at most
    FLUSH_INTERVAL after it arrived), and ``stmot reindex`` makes a valid bag of them."""
    from stmot_ros.cli import main
    from test.replay.helpers import until

    env = domain.env()
    echo = node("echo", [], env)
    out = tmp_path / "rec"
    player = replay([str(bag100.path), "--rate", "1", "--wait-for-subscribers", "1", "--wait-topics", DETS,
                     "--record", str(out), "--record-topics", "/tracks"], env)
    try:
        until(lambda: partial_count(tmp_path) >= 20, "20 recorded messages on disk", timeout=60)
        on_disk = partial_count(tmp_path)
        player.signal(signal.SIGKILL)
        assert player.finish() == -signal.SIGKILL
    finally:
        player.stop()
        echo.stop()
    (hidden,) = tmp_path.glob(".rec.partial-*")
    assert not out.exists()
    # a later recording to the same name reports the leftover (never deletes it)
    again = replay([str(bag100.path), "--rate", "0", "--topics", DETS, "--record", str(out), "--record-topics",
                    DETS, "--record-idle", "0.2"], env)
    assert again.finish() == 0, again.stderr
    assert str(hidden) in again.stderr and "stmot reindex" in again.stderr and hidden.is_dir()
    recovered = tmp_path / "recovered"
    assert main(["reindex", str(hidden), "-o", str(recovered)]) == 0
    msgs = read_rosbags(recovered)["/tracks"]
    assert on_disk <= len(msgs) < 100
    assert [(m.header.stamp.sec, m.header.stamp.nanosec) for _, m in msgs] == bag100.stamps[:len(msgs)]
    assert len(read_mcap(recovered)["/tracks"]) == len(msgs)  # the independent decoder too
    custom = custom_data(recovered)
    assert custom["stmot.complete"] == "false" and custom["stmot.log_time"] == "receive"
    assert "stmot.source_bag" in custom  # the recording's custom_data, written at open, survives the kill
