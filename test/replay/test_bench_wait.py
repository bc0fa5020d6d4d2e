"""``python -m stmot_ros.replay.bench lockstep-wait`` (:mod:`stmot_ros.replay.bench_wait`) runs: a few frames
of each wait through an echo process on a claimed domain (no timings are checked)."""
from __future__ import annotations

import json
import subprocess
import sys

from test.replay.helpers import REPO, TIMEOUT
from test.ros_env import DomainClaim


def test_every_wait_gets_every_frame_back(domain: DomainClaim) -> None:
    proc = subprocess.run([sys.executable, "-m", "stmot_ros.replay.bench", "lockstep-wait", "--frames", "12",
                           "--rounds", "2", "--domain", str(domain.domain_id), "--timeout", str(TIMEOUT)],
                          cwd=REPO, env=domain.env(), capture_output=True, text=True, timeout=2 * TIMEOUT)
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout)
    for name in ("player", "private", "single-threaded"):
        assert result[name]["n"] == 12 and 0 < result[name]["p10_us"] <= result[name]["p90_us"], result
    assert set(result["median_round_difference_us"]) == {"player", "single-threaded"} and result["rounds"] == 2
