"""Error type of the bag tools."""
from __future__ import annotations

from stmot_ros.errors import StmotError


class BagError(StmotError):
    """A bag cannot be written or read, or a sequence cannot be converted; the message names the file and
    line, frame or topic that is wrong."""
