"""stmot_ros/commands/bags.py: ``stmot convert``, ``export``, ``info`` and ``reindex`` are its functions, and it
imports nothing heavy until one of them runs (the commands themselves are tested in test/bags/)."""
from __future__ import annotations

import subprocess
import sys

import pytest

from stmot_ros.cli import build_parser
from stmot_ros.commands import bags
from stmot_ros.errors import StmotError

HEAVY = ("tqdm", "tabulate", "numpy", "cv2", "yaml", "scipy", "rosbags", "mcap", "trackeval", "rclpy")


def test_the_parser_wires_convert_export_info_and_reindex_here() -> None:
    parser = build_parser()
    assert parser.parse_args(["convert", "seq", "-o", "bags"]).func is bags.cmd_convert
    assert parser.parse_args(["convert", "seq", "--bench"]).func is bags.cmd_convert
    assert parser.parse_args(["export", "bag", "-o", "out.txt"]).func is bags.cmd_export
    assert parser.parse_args(["info", "bag"]).func is bags.cmd_info
    assert parser.parse_args(["reindex", "bag"]).func is bags.cmd_reindex


def test_importing_it_loads_nothing_heavy() -> None:
    code = ("import sys, stmot_ros.commands.bags\n"
            f"print(','.join(sorted(m for m in sys.modules if m.split('.')[0] in {HEAVY!r})))\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == ""


def test_convert_without_an_output_folder_says_so() -> None:
    with pytest.raises(StmotError, match=r"^convert: -o/--output is required"):
        bags.cmd_convert(build_parser().parse_args(["convert", "seq"]))
