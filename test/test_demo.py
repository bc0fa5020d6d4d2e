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
    metrics = json.loads((out / "metrics.json").read_text())["combined"]
    assert metrics["MOTA"] > 30.0 and metrics["IDF1"] > 40.0, metrics
    cap = cv2.VideoCapture(str(out / "demo.mp4"))
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == 60
    assert cv2.imread(str(out / "demo.png")) is not None
    assert (out / "recorded" / "metadata.yaml").is_file()
