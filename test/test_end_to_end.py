"""End to end over real DDS: MOT15 -> bag -> stmot_node (own process) -> replay + record -> export -> eval.

The transport must change nothing: the recorded tracks equal ``stmot track`` on the same sequence with the same
config, row for row, and no frame is lost at ``--rate 1`` with reliable QoS.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from stmot_ros.core.config import preset
from test.node.harness import node_process
from test.ros_env import claim_domain

pytest.importorskip("vision_msgs.msg")

START = "2015-01-01T00:00:00Z"
NODE_ARGS = ["-p", "reliable:=true", "-p", "calibrate:=false", "-p", "image_transport:=compressed",
             "-r", "image:=/camera/image_raw", "-r", "detections:=/detections",
             "-r", "camera_info:=/camera/camera_info", "-r", "odom:=/odom", "-r", "tracks:=/tracks"]


def stmot(*args: str, env: dict[str, str] | None = None, timeout: float = 300) -> subprocess.CompletedProcess:
    proc = subprocess.run([sys.executable, "-m", "stmot_ros.cli", *args], env=env, capture_output=True,
                          text=True, timeout=timeout)
    assert proc.returncode == 0, f"stmot {' '.join(args)} failed:\n{proc.stdout}\n{proc.stderr}"
    return proc


@pytest.fixture(scope="module")
def campus(mot15: Path, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, Path]:
    """(sequence folder, converted bag, offline results folder) for TUD-Campus."""
    root = tmp_path_factory.mktemp("e2e")
    seq = mot15 / "TUD-Campus"
    stmot("convert", str(seq), "-o", str(root / "bags"), "-q", "--start-time", START)
    stmot("track", str(seq), "-o", str(root / "offline"), "-q")
    return seq, root / "bags" / "TUD-Campus", root / "offline"


def _replay_through_node(bag: Path, out: Path, rate: str, *extra: str) -> Path:
    rec = out / "recorded"
    with claim_domain() as claim, node_process(claim, NODE_ARGS, out / "node.log"):
        stmot("replay", str(bag), "--rate", rate, *extra, "--topics", "/camera/image_raw/compressed",
              "/detections", "/camera/camera_info", "/odom", "--wait-for-subscribers", "1",
              "--wait-topics", "/camera/image_raw/compressed", "/detections",
              "--record", str(rec), "--record-topics", "/tracks", "-q", env=claim.env())
    results = out / "results"
    results.mkdir()
    stmot("export", str(rec), "--topic", "/tracks", "-o", str(results / "TUD-Campus.txt"),
          "--frame-rate", "25", "--start-time", START)
    return results


def _rows(path: Path) -> np.ndarray:
    return np.loadtxt(path, delimiter=",", ndmin=2)


@pytest.mark.parametrize("mode", ["lockstep", "rate1"])
def test_transport_changes_nothing(campus: tuple[Path, Path, Path], tmp_path: Path, mode: str) -> None:
    seq, bag, offline = campus
    # the default preset holds each frame back output_lag frames: lockstep waits for frame k-lag before k+1
    extra = ("--lockstep", "--lockstep-ahead", str(preset("default").output_lag)) if mode == "lockstep" else ()
    results = _replay_through_node(bag, tmp_path, "0" if mode == "lockstep" else "1", *extra)
    online, ref = _rows(results / "TUD-Campus.txt"), _rows(offline / "TUD-Campus.txt")
    assert online.shape == ref.shape, f"{len(online)} rows through the node vs {len(ref)} offline"
    np.testing.assert_allclose(online, ref, atol=0.011)  # both written with 2 decimals
    a = stmot("eval", "--gt", str(seq), "--results", str(results)).stdout
    b = stmot("eval", "--gt", str(seq), "--results", str(offline)).stdout
    assert a == b
