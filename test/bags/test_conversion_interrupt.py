"""An error or Ctrl-C (SIGINT, also SIGTERM) during a conversion leaves no half-written bag where a finished
one is expected: no bag at all, or the previous bag untouched, and no temporary folder."""
from __future__ import annotations

import signal
import subprocess
import sys
from pathlib import Path

import pytest

import stmot_ros.bags.conversion as conversion
from stmot_ros.bags import ConvertOptions, convert_sequence

from .conftest import SeqFactory

REPO = Path(__file__).resolve().parents[2]


def listing(path: Path) -> list[str]:
    return sorted(p.name for p in path.iterdir()) if path.exists() else []


def test_injected_failure_mid_conversion(make_seq: SeqFactory, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    seq, out = make_seq(frames=30), tmp_path / "out"
    real = conversion._load_image
    calls = []

    def failing(*args: object, **kwargs: object):
        calls.append(1)
        if len(calls) == 20:
            raise RuntimeError("injected failure")
        return real(*args, **kwargs)

    monkeypatch.setattr(conversion, "_load_image", failing)
    with pytest.raises(RuntimeError, match="injected failure"):
        convert_sequence(seq, out)
    assert listing(out) == []
    monkeypatch.setattr(conversion, "_load_image", real)
    good = convert_sequence(seq, out).bag
    before = {p.name: p.read_bytes() for p in good.iterdir()}
    calls.clear()
    monkeypatch.setattr(conversion, "_load_image", failing)
    with pytest.raises(RuntimeError, match="injected failure"):
        convert_sequence(seq, out, ConvertOptions(overwrite=True, class_id="other"))
    assert listing(out) == ["SEQ-01"] and {p.name: p.read_bytes() for p in good.iterdir()} == before


SCRIPT = """
import os, signal, sys
import stmot_ros.bags.conversion as conversion
from stmot_ros.cli import main
real = conversion._load_image
calls = []
def hook(*args, **kwargs):
    calls.append(1)
    if len(calls) == int(sys.argv[2]):
        os.kill(os.getpid(), getattr(signal, sys.argv[1]))
    return real(*args, **kwargs)
conversion._load_image = hook
sys.exit(main(["convert", *sys.argv[3:], "-q"]))
"""


def run_cli(sig: str, at_frame: int, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", SCRIPT, sig, str(at_frame), *args], cwd=REPO, text=True,
                          capture_output=True, timeout=120)


@pytest.mark.parametrize("sig", ["SIGINT", "SIGTERM"])
def test_signal_during_conversion(make_seq: SeqFactory, tmp_path: Path, sig: str) -> None:
    seq, out = make_seq(frames=40), tmp_path / "out"
    proc = run_cli(sig, 25, str(seq), "-o", str(out))
    assert proc.returncode == 130, proc.stderr
    assert "interrupted" in proc.stderr
    assert listing(out) == []
    # again over a finished bag, with --overwrite: the finished bag stays as it was
    assert run_cli(sig, 10**6, str(seq), "-o", str(out)).returncode == 0
    before = {p.name: p.read_bytes() for p in (out / "SEQ-01").iterdir()}
    proc = run_cli(sig, 25, str(seq), "-o", str(out), "--overwrite", "--class-id", "other")
    assert proc.returncode == 130, proc.stderr
    assert listing(out) == ["SEQ-01"]
    assert {p.name: p.read_bytes() for p in (out / "SEQ-01").iterdir()} == before


def test_sigint_in_the_second_of_two_sequences(make_seq: SeqFactory, tmp_path: Path) -> None:
    make_seq(name="A", frames=10)
    make_seq(name="B", frames=30)
    out = tmp_path / "out"
    proc = run_cli("SIGINT", 10 + 15, str(tmp_path / "data"), "-o", str(out))
    assert proc.returncode == 130, proc.stderr
    assert listing(out) == ["A"]  # A was finished before the interrupt; B left nothing
    assert listing(out / "A") == ["A.mcap", "metadata.yaml"]


def test_signal_handlers_are_restored(make_seq: SeqFactory, tmp_path: Path) -> None:
    from stmot_ros.cli import main
    before = signal.getsignal(signal.SIGTERM)
    assert main(["convert", str(make_seq()), "-o", str(tmp_path / "out"), "-q"]) == 0
    assert signal.getsignal(signal.SIGTERM) is before
