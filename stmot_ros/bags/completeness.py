"""Whether a recording is complete, and the ``<results>.txt.incomplete`` sidecar that carries it on to results.

A bag recorded by ``stmot replay --record`` (:class:`~stmot_ros.replay.recorder.Recorder`) says in its
``custom_data`` whether the replay finished: ``stmot.complete`` ``"true"`` or ``"false"`` with
``stmot.incomplete_reason`` and, when known, ``stmot.frames_expected`` / ``stmot.frames_played``; ``stmot
reindex`` marks a recovered bag incomplete the same way. A bag without ``stmot.complete`` (a conversion, a
bag of another recorder) counts as complete. The frames a recording should hold are
``stmot.frames_expected``, else ``stmot.frames`` (the played bag's frame count, which the recorder copies).

``stmot export --allow-incomplete`` writes, beside ``OUT.txt``, the JSON sidecar ``OUT.txt.incomplete``
(``bag``, ``topic``, ``reason``, ``frames_expected``, ``frames_present``, ``frames_missing``); ``stmot eval``
refuses a results file that has one unless it is given ``--allow-incomplete`` too. An export of a complete
bag removes a stale sidecar.
"""
from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from stmot_ros.bags.errors import BagError
from stmot_ros.textfile import write_text_atomic

__all__ = ["Incomplete", "incomplete_from", "read_sidecar", "remove_sidecar", "sidecar_path", "write_sidecar"]

SUFFIX = ".incomplete"


@dataclass(frozen=True)
class Incomplete:
    """An incomplete recording's (or results file's) reason and frame counts (None: unknown)."""

    bag: str
    topic: str
    reason: str
    frames_expected: int | None
    frames_present: int

    @property
    def frames_missing(self) -> int | None:
        if self.frames_expected is None:
            return None
        return max(0, self.frames_expected - self.frames_present)

    def counts(self) -> str:
        """``108 of 179 frames (71 missing)``, or ``108 frames (how many were expected is unknown)``."""
        if self.frames_expected is None:
            return f"{self.frames_present} frames (how many were expected is unknown)"
        return f"{self.frames_present} of {self.frames_expected} frames ({self.frames_missing} missing)"

    def to_json(self) -> dict[str, Any]:
        return {**asdict(self), "frames_missing": self.frames_missing}


def _int(custom: Mapping[str, str], key: str) -> int | None:
    try:
        return int(custom[key])
    except (KeyError, ValueError):
        return None


def incomplete_from(custom: Mapping[str, str], *, bag: Path | str, topic: str,
                    frames_present: int) -> Incomplete | None:
    """The :class:`Incomplete` of a bag whose ``custom_data`` is ``custom`` (None when it is complete)."""
    if custom.get("stmot.complete", "true").strip().lower() != "false":
        return None
    expected = _int(custom, "stmot.frames_expected")
    if expected is None:
        expected = _int(custom, "stmot.frames")
    return Incomplete(str(bag), topic, custom.get("stmot.incomplete_reason", "no reason recorded"), expected,
                      frames_present)


def sidecar_path(results: Path | str) -> Path:
    results = Path(results)
    return results.with_name(results.name + SUFFIX)


def write_sidecar(results: Path | str, info: Incomplete) -> Path:
    """Write ``RESULTS.incomplete`` (JSON) atomically; BagError naming it when that fails."""
    path = sidecar_path(results)
    write_text_atomic(path, json.dumps(info.to_json(), indent=2) + "\n", "sidecar")
    return path


def remove_sidecar(results: Path | str) -> None:
    try:
        sidecar_path(results).unlink(missing_ok=True)
    except OSError as e:
        raise BagError(f"{sidecar_path(results)}: cannot remove the stale sidecar: {e}") from None


def read_sidecar(results: Path | str) -> Incomplete | None:
    """The :class:`Incomplete` of a results file's sidecar (None when it has none); a sidecar that cannot
    be read still marks the file incomplete (reason: why it cannot be read)."""
    path = sidecar_path(results)
    if not path.exists():
        return None
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
        expected = doc.get("frames_expected")
        return Incomplete(str(doc.get("bag", "")), str(doc.get("topic", "")), str(doc.get("reason", "")),
                          int(expected) if expected is not None else None, int(doc.get("frames_present", 0)))
    except (OSError, UnicodeDecodeError, ValueError, TypeError, AttributeError) as e:
        return Incomplete("", "", f"its sidecar {path} cannot be read ({e})", None, 0)
