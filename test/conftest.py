"""Shared fixtures: where the MOT15 data lives."""
from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def mot15_root() -> Path | None:
    """The MOT15 folder from ``STMOT_MOT15`` or ``../shared/mot15``, or None when neither exists."""
    env = os.environ.get("STMOT_MOT15")
    candidates = [Path(env)] if env else []
    candidates.append(REPO.parent / "shared" / "mot15")
    for c in candidates:
        if c.is_dir():
            return c
    return None


@pytest.fixture(scope="session")
def mot15() -> Path:
    """Path to the MOT15 folder holding TUD-Campus, TUD-Stadtmitte, ADL-Rundle-6; skips when absent."""
    root = mot15_root()
    if root is None:
        pytest.skip("MOT15 data not found: set STMOT_MOT15 or place it at ../shared/mot15")
    return root
