"""benchmarks/camera_stillness.py on hand-made sequences: a standing camera measures about 0, a pan its shift."""
from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from benchmarks import camera_stillness
from stmot_ros.mot15 import MOTSequence


def _sequence(root: Path, shift_px: int, frames: int = 5) -> Path:
    """A textured 320x240 scene seen by a camera that pans ``shift_px`` per frame, one detection per frame."""
    seq = root / f"PAN-{shift_px}"
    (seq / "img1").mkdir(parents=True)
    (seq / "det").mkdir()
    rng = np.random.default_rng(1)
    world = cv2.GaussianBlur(rng.integers(0, 255, (240, 400, 3), dtype=np.uint8), (5, 5), 0)
    for k in range(frames):
        assert cv2.imwrite(str(seq / "img1" / f"{k + 1:06d}.png"), world[:, k * shift_px:k * shift_px + 320])
    (seq / "det" / "det.txt").write_text("".join(f"{k + 1},-1,10,10,30,60,50,-1,-1,-1\n" for k in range(frames)))
    (seq / "seqinfo.ini").write_text(f"[Sequence]\nname={seq.name}\nimDir=img1\nframeRate=25\nseqLength={frames}\n"
                                     "imWidth=320\nimHeight=240\nimExt=.png\n")
    return seq


def test_a_standing_camera_moves_no_corner_and_a_pan_by_its_shift(tmp_path: Path, capsys) -> None:
    still, _ = camera_stillness.corner_motion(MOTSequence.open(_sequence(tmp_path, 0)), 320)
    pan, none = camera_stillness.corner_motion(MOTSequence.open(_sequence(tmp_path, 6)), 320)
    assert none == 1 and len(pan) == 4  # the first frame has nothing to compare with
    assert still.max() < 0.1
    np.testing.assert_allclose(pan, 6 / 240 * 100, atol=0.3)  # 2.5 % of the height
    assert camera_stillness.main([str(tmp_path / "PAN-6")]) == 0
    assert "PAN-6" in capsys.readouterr().out
