"""Fixed-lag output: report each frame ``lag`` frames late, with what the following frames showed.

The tracker decides online; this stage only changes *what is reported for a frame*, once the ``lag`` frames
after it have been tracked too (a near-online tracker in MOTChallenge terms: the output for frame t uses frames up
to t + lag). With ``lag = 0`` it reports exactly what :meth:`Tracker.step` returns (tested).

For frame t, a track present in t is reported when, by frame t + lag, it is confirmed and its mean score passes
the report floor (its newest snapshot in the window decides), and

* it was associated in t: its box of frame t (the corrected Kalman box, or the detection box with
  ``report_detection_box``);
* it was not associated in t but is again within the window: the box linearly interpolated between its boxes
  at the last association before t and the first one after (centre and size, in tlwh pixels), and the world
  position likewise when both are known;
* otherwise, as online: its predicted box while it has missed at most the snapshot's own ``report_misses``
  (the tracker's limit for that track, its class and whether the camera stands still), or, for a snapshot
  without one, ``max_predicted`` frames (its class's).

So the ``min_hits`` frames a tentative track needs before confirmation are reported once it is confirmed
(back-filled), a short miss is bridged by interpolation instead of extrapolation, and predicted boxes of a track
that is about to be lost are not reported as if it went on. Scores on MOT15: docs/results.md ("Online and near-online
output").

The window is generic in its frame key (a frame number offline, a stamped header in the node); memory is the
``lag + 1`` newest frames' snapshots plus one snapshot per live track.
"""
from __future__ import annotations

from collections import deque
from typing import Generic, TypeVar

from stmot_ros.core.config import TrackerConfig, class_overrides
from stmot_ros.core.track import TrackOutput, TrackSnapshot

K = TypeVar("K")


class FixedLagOutput(Generic[K]):
    """Holds the snapshots of the newest ``lag`` frames and emits each frame once ``lag`` newer ones arrived.

    ``push(key, snapshots)`` returns the frames now due, oldest first, as ``(key, outputs)``; ``flush()`` emits
    the rest (end of a sequence, a pause in the stream, before a reset).
    """

    def __init__(self, lag: int, max_predicted: int, by_class: dict[str, int] | None = None) -> None:
        """``max_predicted``: frames a missed track's predicted box is reported; ``by_class`` the classes whose
        value differs (their ``report_max_misses`` override), keyed by the snapshots' labels. Both apply only to
        snapshots without their own ``report_misses`` (the tracker's snapshots carry it)."""
        by_class = dict(by_class or {})
        if lag < 0 or min([max_predicted, *by_class.values()]) < 0:
            raise ValueError(f"lag and max_predicted must be >= 0, got {lag} and {max_predicted} {by_class}")
        self.lag, self.max_predicted, self.by_class = int(lag), int(max_predicted), by_class
        self._window: deque[tuple[K, dict[int, TrackSnapshot]]] = deque()
        self._last_match: dict[int, TrackSnapshot] = {}  # track id -> its last associated snapshot, emitted

    @classmethod
    def for_config(cls, cfg: TrackerConfig) -> FixedLagOutput[K]:
        """The output stage ``cfg`` asks for: ``output_lag`` frames, ``report_max_misses`` predicted frames."""
        return cls(cfg.output_lag, cfg.report_max_misses, _report_misses_by_class(cfg))

    def follows(self, cfg: TrackerConfig) -> bool:
        """Whether this stage is the one :meth:`for_config` would make for ``cfg``."""
        return (self.lag, self.max_predicted, self.by_class) == (cfg.output_lag, cfg.report_max_misses,
                                                                 _report_misses_by_class(cfg))

    def __len__(self) -> int:
        """Frames pushed but not yet emitted."""
        return len(self._window)

    def pending_ids(self) -> set[int]:
        """Ids of tracks in frames not yet emitted."""
        return {tid for _, snaps in self._window for tid in snaps}

    def push(self, key: K, snapshots: list[TrackSnapshot]) -> list[tuple[K, list[TrackOutput]]]:
        self._window.append((key, {s.track_id: s for s in snapshots}))
        due = []
        while len(self._window) > self.lag:
            due.append(self._emit())
        return due

    def flush(self) -> list[tuple[K, list[TrackOutput]]]:
        due = []
        while self._window:
            due.append(self._emit())
        return due

    def _emit(self) -> tuple[K, list[TrackOutput]]:
        key, snaps = self._window.popleft()
        outputs: list[TrackOutput] = []
        for tid, s in snaps.items():
            latest, after, gap = s, None, 0
            for j, (_, later_snaps) in enumerate(self._window, 1):
                later = later_snaps.get(tid)
                if later is None:  # deleted: ids never come back
                    break
                latest = later
                if after is None and not s.matched and later.matched:
                    after, gap = later, j
            if latest.confirmed and latest.reportable:
                if s.matched:
                    outputs.append(s.output())
                elif after is not None and tid in self._last_match:
                    outputs.append(_interpolate(self._last_match[tid], after, s.misses / (s.misses + gap)))
                elif s.misses <= (self.by_class.get(s.label, self.max_predicted)  # type: ignore[arg-type]
                                  if s.report_misses is None else s.report_misses):
                    outputs.append(s.output())
            if s.matched and self.lag:
                self._last_match[tid] = s
        if self._last_match:
            alive = self.pending_ids()  # a track absent from every newer frame was deleted
            for tid in [t for t in self._last_match if t not in alive]:
                del self._last_match[tid]
        return key, outputs


def _report_misses_by_class(cfg: TrackerConfig) -> dict[str, int]:
    """``report_max_misses`` of the classes whose ``class_overrides`` change it."""
    return {label: int(values["report_max_misses"]) for label, values in class_overrides(cfg.class_overrides).items()
            if "report_max_misses" in values}


def _interpolate(before: TrackSnapshot, after: TrackSnapshot, a: float) -> TrackOutput:
    """The output a fraction ``a`` (0..1) of the way from ``before`` to ``after``; the score of ``before``."""
    box = (1.0 - a) * before.box + a * after.box
    world = None
    if before.world_xy is not None and after.world_xy is not None:
        world = (1.0 - a) * before.world_xy + a * after.world_xy
    elif before.world_xy is not None:
        world = before.world_xy
    return TrackOutput(before.track_id, box, before.score, world, before.label)
