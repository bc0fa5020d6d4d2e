"""``stmot demo`` smoke test: a short generated scene through the real node over DDS, scored, video and plot."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import cv2
import pytest

from test.ros_env import claim_domain

pytest.importorskip("vision_msgs.msg")


def test_demo_runs_end_to_end(tmp_path: Path) -> None:
    out = tmp_path / "demo"
    with claim_domain() as claim:
        proc = subprocess.run([sys.executable, "-m", "stmot_ros.cli", "demo", "-o", str(out), "--duration", "3",
                               "--size", "480x270"], env=claim.env(), capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "COMBINED" in proc.stdout and "done in" in proc.stdout
    report = json.loads((out / "metrics.json").read_text())
    metrics = report["combined"]
    assert metrics["MOTA"] > 30.0 and metrics["IDF1"] > 40.0, metrics
    lat = report["latency_ms"]  # image published -> its tracks received, every frame
    assert lat["frames"] == 60 and 0 < lat["p50"] <= lat["p99"] <= lat["max"] < 10_000, lat
    cap = cv2.VideoCapture(str(out / "demo.mp4"))
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == 60
    assert cv2.imread(str(out / "demo.png")) is not None
    assert (out / "recorded" / "metadata.yaml").is_file()


def test_the_node_on_a_generated_drive_equals_offline_tracking(tmp_path: Path) -> None:
    """Calibration on (camera_info, /tf_static, odometry at 50 Hz between the frames): the demo's tracks through
    the node equal ``stmot track`` on the MOT folder with its calibration sidecar, row for row. The node waits
    for the odometry sample after each frame (``odom_wait``), so eq. 1 interpolates as offline does."""
    import numpy as np

    out = tmp_path / "demo"
    with claim_domain() as claim:
        proc = subprocess.run([sys.executable, "-m", "stmot_ros.cli", "demo", "-o", str(out), "--duration", "6",
                               "--size", "480x270", "--no-video"], env=claim.env(), capture_output=True,
                              text=True, timeout=300)
        assert proc.returncode == 0, proc.stdout + proc.stderr
        off = subprocess.run([sys.executable, "-m", "stmot_ros.cli", "track", str(out / "input_mot"), "-o",
                              str(tmp_path / "offline"), "--preset", "vehicle"], env=claim.env(),
                             capture_output=True, text=True, timeout=300)
    assert off.returncode == 0, off.stderr
    node = np.loadtxt(out / "results" / "synth.txt", delimiter=",", ndmin=2)
    offline = np.loadtxt(tmp_path / "offline" / "synth.txt", delimiter=",", ndmin=2)
    assert len(node) > 100 and node.shape == offline.shape, (node.shape, offline.shape)
    np.testing.assert_allclose(node, offline, atol=0.011)


def test_demo_on_a_mot15_sequence_equals_offline_tracking(mot15: Path, tmp_path: Path) -> None:
    """``stmot demo --mot15``: TUD-Campus through the node with the default (online) preset, in lockstep
    gives the rows of ``stmot track``."""
    import numpy as np

    out = tmp_path / "demo"
    with claim_domain() as claim:
        proc = subprocess.run([sys.executable, "-m", "stmot_ros.cli", "demo", "--mot15", str(mot15 / "TUD-Campus"),
                               "-o", str(out), "--no-video"], env=claim.env(), capture_output=True, text=True,
                              timeout=300)
        assert proc.returncode == 0, proc.stdout + proc.stderr
        off = subprocess.run([sys.executable, "-m", "stmot_ros.cli", "track", str(mot15 / "TUD-Campus"), "-o",
                              str(tmp_path / "offline")], env=claim.env(), capture_output=True, text=True,
                             timeout=300)
    assert off.returncode == 0, off.stderr
    node = np.loadtxt(out / "results" / "TUD-Campus.txt", delimiter=",", ndmin=2)
    offline = np.loadtxt(tmp_path / "offline" / "TUD-Campus.txt", delimiter=",", ndmin=2)
    assert node.shape == offline.shape, (node.shape, offline.shape)
    np.testing.assert_allclose(node, offline, atol=0.011)
    assert json.loads((out / "metrics.json").read_text())["latency_ms"]["frames"] == 71
