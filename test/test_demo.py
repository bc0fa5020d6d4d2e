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
    for the odometry sample after each frame (``odom_wait``), so the ego pose is interpolated as offline."""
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
    _nearest_track_is_the_nearest_object(out)


def _nearest_track_is_the_nearest_object(out: Path) -> None:
    """The plot's nearest-track distance (track world positions minus the /odom pose) follows the true distance
    of the nearest object within the safe distance (scene.json), frame by frame."""
    import numpy as np

    from stmot_ros.demo import read_trace
    trace = read_trace(out / "recorded", out / "input", {})
    assert len(trace.latency_ms) == 0 and len(trace.nearest_frames) > 60
    scene = json.loads((out / "input_mot" / "scene.json").read_text())

    from stmot_ros.core.config import preset
    safe = preset("vehicle").safe_distance
    # the vehicle preset places a labelled box by its class's size prior: at the object's centre
    truth = {fr["frame"]: min((d for d in fr["distance"] if d <= safe), default=np.nan) for fr in scene["frames"]}
    err = np.array([abs(d - truth[int(k)]) / truth[int(k)] for k, d in zip(trace.nearest_frames, trace.nearest_m)])
    # 11.5 % measured: the prior's sizes are KITTI's, the generated objects' differ by some 5 %, and their boxes
    # jitter by 5 % (docs/calibration.md); a track placed at another object or off the frame is off by far more
    assert np.nanmedian(err) < 0.15, np.nanmedian(err)
    assert (trace.nearest_m <= safe * 1.1).all()


def test_plot_has_a_latency_scale_for_the_steady_state(tmp_path: Path) -> None:
    """The latency axis ends at 1.5 x p95, so one slow start-up frame does not flatten it; the plot gets its
    distance panel only when tracks carry world positions."""
    import numpy as np

    from stmot_ros.demo import RunTrace, latency_scale, plot_run
    lat = np.concatenate([[235.0], np.full(99, 8.0)])
    assert latency_scale(lat) == 12.0
    assert latency_scale(np.arange(1.0, 21.0)) == 1.5 * np.percentile(np.arange(1.0, 21.0), 95)
    rows = np.array([[1, 1], [1, 2], [2, 1]], float)
    frames = np.arange(1, 101)
    for placed, name in ((True, "three.png"), (False, "two.png")):
        trace = RunTrace(frames, lat, frames if placed else np.zeros(0, int), np.full(100 if placed else 0, 20.0))
        plot_run(tmp_path / name, rows, 100, 20.0, trace, 50.0)
    three, two = cv2.imread(str(tmp_path / "three.png")), cv2.imread(str(tmp_path / "two.png"))
    assert three.shape[1] == two.shape[1] and three.shape[0] > 1.3 * two.shape[0]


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
