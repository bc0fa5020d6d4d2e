"""Error types of stmot_ros. Every error message names the file and line, topic or field that is wrong."""
from __future__ import annotations


class StmotError(Exception):
    """Base class of every error stmot_ros raises on purpose."""


class ConfigError(StmotError, ValueError):
    """A configuration value or file is invalid."""


class DatasetError(StmotError):
    """A MOTChallenge sequence folder or one of its files is missing or malformed."""


class EvaluationError(StmotError):
    """Ground truth or results cannot be scored."""
