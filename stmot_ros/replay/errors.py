"""Error type of the bag player and recorder (``stmot replay``)."""
from __future__ import annotations

from stmot_ros.errors import StmotError


class ReplayError(StmotError):
    """A bag cannot be played or recorded; the message names the bag and, where it applies, the topic."""
