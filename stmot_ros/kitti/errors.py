"""Error types of :mod:`stmot_ros.kitti`; messages name the file and line (or folder, sequence) that is wrong."""
from __future__ import annotations

from stmot_ros.errors import EvaluationError, StmotError


class KittiError(StmotError):
    """A KITTI tracking folder, one of its files, or a KITTI results file is missing or malformed."""


class KittiEvaluationError(KittiError, EvaluationError):
    """KITTI results cannot be scored (missing results, TrackEval refusing the staged files)."""
