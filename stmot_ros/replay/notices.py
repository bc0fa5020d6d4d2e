"""What the player and recorder say on stderr: :func:`say` prints one ``stmot replay: ...`` line, and
:class:`WaitNotice` says once what a wait is for when it lasts more than a second."""
from __future__ import annotations

import sys
import time
from collections.abc import Callable

NOTICE_AFTER_S = 1.0  # a wait longer than this says what it waits for, once


def say(text: str) -> None:
    """Print ``stmot replay: TEXT`` on stderr at once (warnings and notices; stdout carries the summary)."""
    print(f"stmot replay: {text}", file=sys.stderr, flush=True)


class WaitNotice:
    """Prints ``stmot replay: waiting for WHAT`` on stderr, once, when a wait has lasted ``after`` seconds.

    ``what`` is a string or a function giving it (evaluated only when the line is printed)."""

    def __init__(self, what: str | Callable[[], str], after: float = NOTICE_AFTER_S) -> None:
        self._what = what
        self._due = time.monotonic() + after
        self.said = False

    def tick(self) -> None:
        if not self.said and time.monotonic() >= self._due:
            self.said = True
            say(f"waiting for {self._what() if callable(self._what) else self._what}")
