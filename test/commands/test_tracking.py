"""stmot_ros/commands/tracking.py: ``stmot track``, ``eval`` and ``bench`` are its functions, and it imports
nothing heavy until one of them runs (the commands themselves are tested in test/test_cli.py and beside the
library they drive)."""
from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import pytest

from stmot_ros.cli import build_parser
from stmot_ros.commands import tracking
from stmot_ros.errors import StmotError

HEAVY = ("tqdm", "tabulate", "numpy", "cv2", "yaml", "scipy", "rosbags", "mcap", "trackeval", "rclpy")


def test_the_parser_wires_track_eval_and_bench_here() -> None:
    parser = build_parser()
    assert parser.parse_args(["track", "seq", "-o", "out"]).func is tracking.cmd_track
    assert parser.parse_args(["eval", "--gt", "seq", "--results", "out"]).func is tracking.cmd_eval
    assert parser.parse_args(["bench"]).func is tracking.cmd_bench


def test_importing_it_loads_nothing_heavy() -> None:
    code = ("import sys, stmot_ros.commands.tracking\n"
            f"print(','.join(sorted(m for m in sys.modules if m.split('.')[0] in {HEAVY!r})))\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == ""


def test_kitti_options_on_motchallenge_paths_name_the_option_and_the_command() -> None:
    args = argparse.Namespace(sequences=None, detector=None, image_size=(64, 48))
    with pytest.raises(StmotError, match=r"^--image-size applies to a KITTI tracking folder only .* given to eval$"):
        tracking._no_kitti_options(args, "eval")
    tracking._no_kitti_options(argparse.Namespace(sequences=None, detector=None, image_size=None), "track")
    assert tracking._kitti_root([Path("a"), Path("b")]) is None
