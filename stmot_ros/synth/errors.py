"""Error type of the synthetic driving-scene generator."""
from __future__ import annotations

from stmot_ros.errors import StmotError


class SynthError(StmotError, ValueError):
    """A generator option is invalid or the output cannot be written (the message names the field or path)."""
