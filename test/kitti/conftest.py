"""Fixtures of the KITTI tests: where the KITTI data lives, and a tiny KITTI folder written by hand."""
from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
CALIB_P2 = "721.5377 0 609.5593 44.85728 0 721.5377 172.854 0.2163791 0 0 1 0.002745884"


def kitti_root() -> Path | None:
    """The KITTI tracking folder from ``STMOT_KITTI`` or ``../shared/kitti``, or None when neither exists."""
    env = os.environ.get("STMOT_KITTI")
    candidates = [Path(env)] if env else []
    candidates.append(REPO.parent / "shared" / "kitti")
    for c in candidates:
        if (c / "calib").is_dir():
            return c
    return None


@pytest.fixture(scope="session")
def kitti() -> Path:
    """Path to the shared KITTI tracking folder (label_02, calib, poses, det/pointrcnn); skips when absent."""
    root = kitti_root()
    if root is None:
        pytest.skip("KITTI data not found: set STMOT_KITTI or place it at ../shared/kitti")
    return root


def label_line(frame: int, tid: int, typ: str, box: tuple[float, float, float, float],
               truncated: int = 0, occluded: int = 0) -> str:
    """A label_02 row with box (x1, y1, x2, y2) and made-up 3D fields."""
    x1, y1, x2, y2 = box
    return (f"{frame} {tid} {typ} {truncated} {occluded} -1.5 {x1} {y1} {x2} {y2} "
            "1.5 1.6 3.9 1.0 1.6 20.0 -1.57")


def write_tiny_kitti(root: Path, seq: str = "0001", frames: int = 4) -> Path:
    """A KITTI folder of one sequence: ``frames`` identity-rotation poses 1 m apart, one Car track (id 7)
    and a DontCare region in every frame, two car detections and one pedestrian detection in frame 0."""
    for d in ("calib", "label_02", "poses", "det/pointrcnn/Car", "det/pointrcnn/Pedestrian"):
        (root / d).mkdir(parents=True, exist_ok=True)
    (root / "calib" / f"{seq}.txt").write_text(f"P0: {CALIB_P2}\nP2: {CALIB_P2}\nR_rect 1 0 0 0 1 0 0 0 1\n")
    (root / "poses" / f"{seq}.txt").write_text(
        "".join(f"1 0 0 0 0 1 0 0 0 0 1 {float(i)}\n" for i in range(frames)))
    lines = [label_line(f, 7, "Car", (100 + 10 * f, 100, 200 + 10 * f, 180)) for f in range(frames)]
    lines += [f"{f} -1 DontCare -1 -1 -10 600 100 700 200 -1000 -1000 -1000 -10 -1 -1 -1" for f in range(frames)]
    (root / "label_02" / f"{seq}.txt").write_text("\n".join(lines) + "\n")
    (root / "det/pointrcnn/Car" / f"{seq}.txt").write_text(
        "0,2,100.0,100.0,200.0,180.0,8.5,1.5,1.6,3.9,1.0,1.6,20.0,-1.57,-1.5\n"
        "0,2,300.0,50.0,310.0,90.0,-0.5,1.5,1.6,3.9,1.0,1.6,20.0,-1.57,-1.5\n"
        "2,2,50.0,60.0,50.0,90.0,1.0,1.5,1.6,3.9,1.0,1.6,20.0,-1.57,-1.5\n")
    (root / "det/pointrcnn/Pedestrian" / f"{seq}.txt").write_text("0,1,400,120,430,200,3.25\n")
    return root
