"""Fixtures of the bag tests: small generated MOTChallenge sequences (JPEGs written with cv2.imwrite)."""
from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np
import pytest

SeqFactory = Callable[..., Path]


def write_sequence(root: Path, name: str = "SEQ-01", frames: int = 6, width: int = 64, height: int = 48,
                   fps: float = 25.0, gt: bool = True, seqinfo: bool = True) -> Path:
    """A sequence folder with ``frames`` noise JPEGs, two detections and two ground-truth boxes per frame."""
    seq = root / name
    (seq / "img1").mkdir(parents=True)
    rng = np.random.default_rng(len(name) + frames)
    for k in range(1, frames + 1):
        img = rng.integers(0, 255, (height, width, 3), dtype=np.uint8)
        assert cv2.imwrite(str(seq / "img1" / f"{k:06d}.jpg"), img)
    if seqinfo:
        (seq / "seqinfo.ini").write_text(
            f"[Sequence]\nname={name}\nimDir=img1\nframeRate={fps:g}\nseqLength={frames}\nimWidth={width}\n"
            f"imHeight={height}\nimExt=.jpg\n", encoding="utf-8")
    (seq / "det").mkdir()
    det = [f"{k},-1,{2 + k},{3.5 + k},10.25,20,{0.5 + k / 10:.3f},-1,-1,-1\n{k},-1,30,5,8,16.5,0.25,-1,-1,-1\n"
           for k in range(1, frames + 1)]
    (seq / "det" / "det.txt").write_text("".join(det), encoding="utf-8")
    if gt:
        (seq / "gt").mkdir()
        rows = [f"{k},1,{1 + k},2,12,22,1,-1,-1,-1\n{k},7,40.5,6,9.75,18,0,-1,-1,-1\n" for k in range(1, frames + 1)]
        (seq / "gt" / "gt.txt").write_text("".join(rows), encoding="utf-8")
    return seq


@pytest.fixture
def make_seq(tmp_path: Path) -> SeqFactory:
    """``make_seq(name=..., frames=..., ...)`` -> a new sequence folder under ``tmp_path/data``."""
    def make(**kwargs: object) -> Path:
        return write_sequence(tmp_path / "data", **kwargs)  # type: ignore[arg-type]
    return make
