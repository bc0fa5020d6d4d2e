"""SynthError is a StmotError, so ``stmot synth`` reports it as one line with exit code 2."""
from __future__ import annotations

from pathlib import Path

import pytest

from stmot_ros.cli import main
from stmot_ros.errors import StmotError
from stmot_ros.synth import SynthError, preset


def test_synth_error_is_a_stmot_error_and_a_value_error() -> None:
    assert issubclass(SynthError, StmotError) and issubclass(SynthError, ValueError)
    with pytest.raises(SynthError, match="fps"):
        preset("default", fps=0.0)


def test_the_command_reports_it_in_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["synth", "-o", str(tmp_path / "s"), "--fps", "0", "-q"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("stmot synth: error: synth option fps=0.0")
