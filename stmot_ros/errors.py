"""Error types of stmot_ros. Every error message names the file and line, topic or field that is wrong.

Each package adds its own subclasses of :class:`StmotError` (``BagError``, ``ReplayError``, ``SynthError``,
``AdapterError``, ...); the command line prints any of them as one line and exits with code 2.
"""
from __future__ import annotations


class StmotError(Exception):
    """Base class of every error stmot_ros raises on purpose."""


class ConfigError(StmotError, ValueError):
    """A configuration value or file is invalid."""


class DatasetError(StmotError):
    """A MOTChallenge sequence folder or one of its files is missing or malformed."""


class ImageError(DatasetError):
    """An image file exists but is not a complete, intact image: truncated, corrupt or undecodable."""


class OutputError(StmotError):
    """An output file or folder cannot be written (not a folder, no permission, disk full); the message names
    the path and the operating system's reason."""


class EvaluationError(StmotError):
    """Ground truth or results cannot be scored."""
