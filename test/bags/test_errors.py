"""BagError is a StmotError: the bag commands report it as one line naming the file, with exit code 2."""
from __future__ import annotations

from pathlib import Path

import pytest

from stmot_ros.bags import BagError, ConvertOptions, convert
from stmot_ros.cli import main
from stmot_ros.errors import StmotError


def test_bag_error_is_a_stmot_error() -> None:
    assert issubclass(BagError, StmotError) and not issubclass(BagError, ValueError)
    with pytest.raises(BagError, match="hfov_deg=200"):
        ConvertOptions(hfov_deg=200.0)


def test_library_wraps_the_data_set_errors(tmp_path: Path) -> None:
    """A DatasetError of the sequence reader reaches a bag caller as a BagError naming the path."""
    with pytest.raises(BagError, match=r"missing: not a folder"):
        convert([tmp_path / "missing"], tmp_path / "out")


def test_the_command_reports_it_in_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["convert", str(tmp_path / "missing"), "-o", str(tmp_path / "out"), "-q"]) == 2
    err = capsys.readouterr().err
    assert err == f"stmot convert: error: {tmp_path / 'missing'}: not a folder\n"
