"""Generator throughput in frames/s (printed; no timed assertion: the machine is shared)."""
from __future__ import annotations

from pathlib import Path

import pytest

from stmot_ros.synth import generate, preset


@pytest.mark.parametrize("size, images", [((1280, 720), True), ((640, 360), True), ((1280, 720), False)])
def test_throughput(tmp_path: Path, size: tuple[int, int], images: bool) -> None:
    res = generate(preset("default", duration=3.0, width=size[0], height=size[1], images=images), tmp_path / "run")
    print(f"\nsynth throughput {size[0]}x{size[1]} {'images' if images else 'no images'}: {res.fps:.1f} frames/s "
          f"({res.frames} frames in {res.seconds:.2f} s, start-up included)")
    assert res.frames == 60 and res.fps > 0
