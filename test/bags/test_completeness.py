"""completeness: custom_data -> incomplete or not; the results sidecar written, read and removed."""
from __future__ import annotations

from pathlib import Path

from stmot_ros.bags.completeness import (Incomplete, incomplete_from, read_sidecar, remove_sidecar, sidecar_path,
                                         write_sidecar)


def test_incomplete_from_custom_data() -> None:
    assert incomplete_from({}, bag="b", topic="/tracks", frames_present=3) is None
    assert incomplete_from({"stmot.complete": "true"}, bag="b", topic="/tracks", frames_present=3) is None
    info = incomplete_from({"stmot.complete": "false", "stmot.incomplete_reason": "timeout",
                            "stmot.frames_expected": "179", "stmot.frames": "200"}, bag="b", topic="/tracks",
                           frames_present=108)
    assert info == Incomplete("b", "/tracks", "timeout", 179, 108) and info.frames_missing == 71
    # without frames_expected, the played bag's frame count; without either, unknown
    assert incomplete_from({"stmot.complete": "false", "stmot.frames": "200"}, bag="b", topic="/t",
                           frames_present=5).frames_expected == 200
    unknown = incomplete_from({"stmot.complete": "false", "stmot.frames_expected": "x"}, bag="b", topic="/t",
                              frames_present=5)
    assert unknown.reason == "no reason recorded" and unknown.frames_missing is None


def test_sidecar_round_trip(tmp_path: Path) -> None:
    res = tmp_path / "SEQ.txt"
    assert read_sidecar(res) is None
    info = Incomplete("bags/rec", "/tracks", "interrupted", 10, 4)
    assert write_sidecar(res, info) == sidecar_path(res) == tmp_path / "SEQ.txt.incomplete"
    assert read_sidecar(res) == info
    sidecar_path(res).write_text("{not json")
    broken = read_sidecar(res)
    assert broken is not None and "cannot be read" in broken.reason  # still marks the results incomplete
    remove_sidecar(res)
    assert read_sidecar(res) is None
    remove_sidecar(res)  # nothing to remove is fine
