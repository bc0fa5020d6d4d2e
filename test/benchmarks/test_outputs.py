"""benchmarks/outputs.py: the files asked for, and one line with exit code 2 for a user's error."""
from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from benchmarks.outputs import exit_code, finish, write_outputs
from stmot_ros.errors import StmotError


def test_only_the_files_asked_for_are_written(tmp_path: Path) -> None:
    write_outputs(None, "# t\n", tmp_path / "r.json", {"a": 1})
    assert json.loads((tmp_path / "r.json").read_text()) == {"a": 1} and len(list(tmp_path.iterdir())) == 1
    write_outputs(tmp_path / "r.md", "# t\n", None, {"a": 2})
    assert (tmp_path / "r.md").read_text() == "# t\n" and json.loads((tmp_path / "r.json").read_text()) == {"a": 1}
    with pytest.raises(ValueError):
        write_outputs(None, "", tmp_path / "n.json", {"x": math.nan}, allow_nan=False)


def test_finish_prints_and_adds_the_seconds(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    finish(["| a |", "|---|"], 0.0, tmp_path / "r.md", tmp_path / "r.json", {"k": [1]})
    out = capsys.readouterr().out
    assert "| a |\n|---|\n" in out and "total " in out
    data = json.loads((tmp_path / "r.json").read_text())
    assert data["k"] == [1] and data["seconds"] > 0
    assert (tmp_path / "r.md").read_text() == "| a |\n|---|\n"


def test_errors_are_one_line_and_exit_code_2(capsys: pytest.CaptureFixture[str]) -> None:
    def bad_input() -> int:
        raise StmotError("x.jsonl:3: not JSON")

    def cannot_write() -> int:
        raise PermissionError(13, "Permission denied", "/out/r.json")
    assert exit_code("bench", lambda: 0) == 0
    assert exit_code("bench", bad_input) == 2 and capsys.readouterr().err == "bench: x.jsonl:3: not JSON\n"
    assert exit_code("bench", cannot_write) == 2
    assert capsys.readouterr().err == "bench: cannot write /out/r.json: Permission denied\n"
