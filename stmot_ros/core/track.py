"""A track: its Kalman state, life-cycle counters and feature models (the tracker's only per-object state)."""
from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np

from stmot_ros.core.calibration import EgoPose


class TrackState(enum.Enum):
    """Life cycle: tentative until ``min_hits`` associations, then confirmed; deleted after too many misses."""

    TENTATIVE = 1
    CONFIRMED = 2
    DELETED = 3


class FeatureModel:
    """Mean of the last ``history`` feature vectors (the paper's spatial / temporal model of a track)."""

    def __init__(self, first: np.ndarray, history: int) -> None:
        self._buffer = np.zeros((history, len(first)), dtype=np.float64)
        self._count = 0
        self.mean = np.asarray(first, dtype=np.float64).copy()
        self.add(first)

    def add(self, feature: np.ndarray) -> None:
        self._buffer[self._count % len(self._buffer)] = feature
        self._count += 1
        self.mean = self._buffer[: min(self._count, len(self._buffer))].mean(axis=0)


@dataclass
class Track:
    """One tracked object. ``mean`` (8,) / ``cov`` (8, 8): Kalman state in xywh pixels (see kalman_filter).

    ``misses`` is N of eq. 4: frames since the last association. ``score`` is the last associated detection's
    score; ``world_xy`` its last world position (metres, odom frame) when calibration is on.
    """

    track_id: int
    mean: np.ndarray
    cov: np.ndarray
    score: float
    state: TrackState = TrackState.TENTATIVE
    hits: int = 1
    age: int = 1
    misses: int = 0
    spatial: FeatureModel | None = None
    temporal: FeatureModel | None = None
    world_xy: np.ndarray | None = None
    world_pose: EgoPose | None = None  # the ego pose at which world_xy was measured (crossing times)
    world_box: np.ndarray | None = None  # the detection box at that pose (the crossing's box)
    foot_xy: np.ndarray | None = None  # its last box foot on the ground (eqs. 2-3): what ego motion projects
    foot_velocity: np.ndarray | None = None  # that foot's smoothed ground velocity (m/s, odom frame)
    last_box: np.ndarray = field(default_factory=lambda: np.zeros(4))
    score_sum: float = 0.0

    @property
    def mean_score(self) -> float:
        """Mean score of the detections associated so far (the track's own confidence)."""
        return self.score_sum / self.hits

    @property
    def is_confirmed(self) -> bool:
        return self.state is TrackState.CONFIRMED

    def box_tlwh(self) -> np.ndarray:
        """Current Kalman box (4,) in tlwh pixels."""
        x, y, w, h = self.mean[:4]
        return np.array([x - w / 2.0, y - h / 2.0, w, h])


@dataclass(frozen=True)
class TrackOutput:
    """A reported track in one frame: id, box (4,) tlwh pixels, score, world position (2,) m or None, and the
    class id of its detections (None when they had none)."""

    track_id: int
    box: np.ndarray
    score: float
    world_xy: np.ndarray | None = None
    label: str | None = None


@dataclass(frozen=True)
class TrackExit:
    """A track ended because its object left the safe-distance circle (eq. 1). Between the track's last position
    inside the circle and the first detected outside, the target's odom coordinates and its image box are
    interpolated linearly to where its distance crosses ``safe_distance``: ``time`` that stamp (s),
    ``world_xy`` (2,) m the crossing point (odom frame), ``box`` (4,) tlwh pixels the box there,
    ``outside_xy`` (2,) m the first position outside; ``score`` the track's last detection score; ``label`` its
    class id, or None; ``ended_after_s`` the seconds from the crossing to the frame that ended the track (exact,
    where ``time`` is float seconds). When the two positions have one stamp, or do not bracket the circle (the
    safe distance changed between them), the crossing is taken as the position outside, at the frame's stamp."""

    track_id: int
    time: float
    world_xy: np.ndarray
    box: np.ndarray
    outside_xy: np.ndarray
    score: float
    label: str | None = None
    ended_after_s: float = 0.0


@dataclass(frozen=True)
class TrackSnapshot:
    """One live track (tentative or confirmed) at the end of a frame.

    ``box`` (4,) tlwh pixels is what would be reported for it now; ``misses`` the frames since its last
    association (0: associated in this frame); ``reportable`` whether its mean score passes the report floor;
    ``world_xy`` (2,) metres in the odom frame, or None; ``label`` the class id of its detections, or None;
    ``report_misses`` the missed frames through which it may be reported (None: the output stage's limit).
    """

    track_id: int
    box: np.ndarray
    score: float
    world_xy: np.ndarray | None
    misses: int
    confirmed: bool
    reportable: bool
    label: str | None = None
    report_misses: int | None = None

    @property
    def matched(self) -> bool:
        return self.misses == 0

    def output(self) -> TrackOutput:
        return TrackOutput(self.track_id, self.box, self.score, self.world_xy, self.label)
