"""The conversion benchmark runs and reports sane figures (speed itself is reported, not asserted here)."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from stmot_ros.bags.bench import bench_convert
from stmot_ros.cli import main

from .conftest import SeqFactory


def test_bench_convert(make_seq: SeqFactory, tmp_path: Path) -> None:
    seq = make_seq(frames=8)
    work = tmp_path / "work"
    work.mkdir()
    b = bench_convert(seq, rounds=2, workdir=work)
    assert b.sequence == "SEQ-01" and b.rounds == 2 and (b.width, b.height) == (64, 48)
    for m in (b.copy, b.default, b.raw):
        assert m is not None and m.frames == 8 and m.seconds > 0 and m.fps > 0 and m.mb_per_s > 0
    assert b.copy.written_bytes == b.copy.image_bytes == b.default.image_bytes
    assert b.default.written_bytes > b.default.image_bytes
    assert b.default_vs_copy > 0
    assert list(work.iterdir()) == []  # everything it wrote is gone
    assert json.loads(json.dumps(b.to_json()))["default"]["frames"] == 8


def test_bench_cli(make_seq: SeqFactory, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "b.json"
    assert main(["convert", str(make_seq(frames=4)), "--bench", "--rounds", "1", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "copy" in text and "default" in text and "raw" in text
    assert set(json.loads(out.read_text())["SEQ-01"]) >= {"copy", "default", "raw", "default_vs_copy"}
