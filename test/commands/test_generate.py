"""stmot_ros/commands/generate.py: ``stmot synth`` and ``demo`` are its functions, and it imports nothing heavy
until one of them runs (the commands themselves are tested in test/synth/test_cli.py and test/test_demo.py)."""
from __future__ import annotations

import subprocess
import sys

import pytest

from stmot_ros.cli import build_parser
from stmot_ros.commands import generate

HEAVY = ("tqdm", "tabulate", "numpy", "cv2", "yaml", "scipy", "rosbags", "mcap", "trackeval", "rclpy")


def test_the_parser_wires_synth_and_demo_here() -> None:
    parser = build_parser()
    assert parser.parse_args(["synth", "-o", "bags/drive"]).func is generate.cmd_synth
    assert parser.parse_args(["demo"]).func is generate.cmd_demo


def test_importing_it_loads_nothing_heavy() -> None:
    code = ("import sys, stmot_ros.commands.generate\n"
            f"print(','.join(sorted(m for m in sys.modules if m.split('.')[0] in {HEAVY!r})))\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == ""


def test_demo_passes_on_only_the_options_given(monkeypatch: pytest.MonkeyPatch) -> None:
    import stmot_ros.demo
    from stmot_ros.demo import DemoOptions

    seen: list[DemoOptions] = []
    monkeypatch.setattr(stmot_ros.demo, "run_demo", lambda opts: seen.append(opts) or {})
    assert generate.cmd_demo(build_parser().parse_args(["demo", "--seed", "7", "--no-video"])) == 0
    assert seen == [DemoOptions(seed=7, video=False)]
