"""Faults of a replay through the real node, over real DDS: ``stmot node`` (own process) killed with SIGKILL in
the middle of ``stmot replay --lockstep --record``.

A killed process says no goodbye: its DDS participant stays in the graph until its lease expires (Fast DDS:
20 s), longer than the lockstep timeout (10 s). The player notices that the node neither sends output nor
answers a parameter request, stops with one line naming the topic, the node and the frame (not a lockstep
timeout), and marks the recording incomplete.
"""
from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest

from stmot_ros.bags.info import bag_info
from test.node.harness import node_process
from test.replay.helpers import replay
from test.ros_env import claim_domain, rclpy_context, wait_for_publishers

pytest.importorskip("vision_msgs.msg")


@pytest.fixture(scope="module")
def drive(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A generated drive of 8 s at 20 Hz (160 frames), small images."""
    root = tmp_path_factory.mktemp("faults_drive")
    subprocess.run([sys.executable, "-m", "stmot_ros.cli", "synth", "-o", str(root / "drive"), "--duration", "8",
                    "--size", "480x270", "--no-mot-images", "-q"], check=True, capture_output=True, timeout=300)
    return root / "drive"


def test_the_node_killed_during_a_lockstep_replay_is_named_and_the_recording_marked_incomplete(
        drive: Path, tmp_path: Path) -> None:
    from vision_msgs.msg import Detection2DArray

    rec = tmp_path / "rec"
    with claim_domain() as claim, \
            node_process(claim, [], tmp_path / "node.log", [sys.executable, "-m", "stmot_ros.cli", "node"]) as node, \
            rclpy_context(claim.domain_id) as ctx:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        probe = rclpy.create_node("faults_probe", context=ctx)
        spin = SingleThreadedExecutor(context=ctx)
        spin.add_node(probe)
        got: list[bytes] = []
        sub = probe.create_subscription(Detection2DArray, "/tracks", got.append, 100, raw=True)
        wait_for_publishers(sub, executor=spin, timeout=60)
        # at the recorded rate, so that the node dies in the middle
        player = replay([str(drive), "--lockstep", "--rate", "1", "--record", str(rec), "-q"], claim.env())
        try:
            deadline = time.monotonic() + 60
            while len(got) < 20:  # the node is answering frames
                assert time.monotonic() < deadline and player.popen.poll() is None, player.stderr
                spin.spin_once(timeout_sec=0.05)
            node.kill()
            rc = player.finish()
        finally:
            player.stop()
            spin.shutdown()
            probe.destroy_node()
    err = player.stderr
    assert rc == 2 and "Traceback" not in err, err
    assert "stmot replay: error: the publisher of /tracks (node /stmot_node) is gone after frame " in err, err
    assert " of 160 (no output for " in err and "no answer to a parameter request" in err, err
    assert "within 10.0 s" not in err  # not the lockstep timeout
    custom = bag_info(rec).custom_data
    assert custom["stmot.complete"] == "false" and "is gone" in custom["stmot.incomplete_reason"], custom
    assert custom["stmot.frames_expected"] == "160" and 0 < int(custom["stmot.frames_played"]) < 160, custom
