"""Error types of the bag player and recorder (``stmot replay``)."""
from __future__ import annotations

from stmot_ros.errors import StmotError


class ReplayError(StmotError):
    """A bag cannot be played or recorded; the message names the bag and, where it applies, the topic."""


class Stopped(Exception):
    """The playback's stop event was set while the player waited (SIGINT, SIGTERM, a caller's ``stop``).

    Not an error: the waits raise it, the player catches it once and reports the playback as interrupted."""
