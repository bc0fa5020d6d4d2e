"""Fixtures of the synth tests: small generated runs, made once per session (generation is deterministic)."""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from stmot_ros.synth import SynthOptions, SynthResult, generate, preset


@dataclass(frozen=True)
class Run:
    """A generated run: its options, result and the parsed scene.json."""

    options: SynthOptions
    result: SynthResult
    scene: dict[str, Any]


def make_run(root: Path, name: str, options: SynthOptions) -> Run:
    options = options.replace(name=name)
    res = generate(options, root / name)
    scene = json.loads((res.mot_dir / "scene.json").read_text(encoding="utf-8"))
    return Run(options, res, scene)


@pytest.fixture(scope="session")
def synth_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("synth")


@pytest.fixture(scope="session")
def clean_run(synth_root: Path) -> Run:
    """Clean preset (no noise), 4 s at 640x360 with images."""
    return make_run(synth_root, "clean", preset("clean", duration=4.0, width=640, height=360))


@pytest.fixture(scope="session")
def default_run(synth_root: Path) -> Run:
    """Default preset (realistic noise), 4 s at 640x360 with images."""
    return make_run(synth_root, "default", preset("default", duration=4.0, width=640, height=360))


@pytest.fixture(scope="session")
def calib_run(synth_root: Path) -> Run:
    """Clean preset, 12 s at 1280x720 without images (labels are still rendered: visibility is exact)."""
    return make_run(synth_root, "calib", preset("clean", duration=12.0, images=False, seed=5))
