"""Step 7, fusion and assignment: pure functions over similarity matrices.

Similarities are (tracks N, detections M) arrays in [0, 1]. :func:`fuse` takes their weighted mean, with pairs
outside the search area made infeasible (``-inf``); :func:`assign` runs the Hungarian algorithm
(``scipy.optimize.linear_sum_assignment``, maximising total similarity over feasible pairs) and rejects pairs
below the threshold given (the tracker's ``association_rule`` says which: the paper's rule assigns every feasible
pair and lets the threshold decide only the model update, docs/fidelity.md). Results are returned as matches
plus the unmatched on both sides. :func:`by_iou` is the second pass's assignment (beyond the paper,
ByteTrack's): the boxes' overlap alone decides; which tracks and detections take part is the tracker's.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from stmot_ros.core.detection import iou_matrix

INFEASIBLE = -np.inf


@dataclass(frozen=True)
class Assignment:
    """``matches`` (K, 2) int rows of (track index, detection index); the rest unmatched, ascending."""

    matches: np.ndarray
    unmatched_tracks: np.ndarray
    unmatched_detections: np.ndarray

    def of_tracks(self, track_index: np.ndarray) -> Assignment:
        """The same assignment with its track indices (rows of the matrix it solved) replaced by
        ``track_index[row]``: for a pass over a subset of the tracks."""
        track_index = np.asarray(track_index, dtype=np.int64)
        matches = np.stack([track_index[self.matches[:, 0]], self.matches[:, 1]], axis=1) \
            if len(self.matches) else self.matches
        return Assignment(matches, track_index[self.unmatched_tracks], self.unmatched_detections)


def fuse(terms: list[tuple[float, np.ndarray]], feasible: np.ndarray) -> np.ndarray:
    """Weighted mean of (weight, similarity) terms; infeasible pairs become ``-inf``.

    Weights are normalised by their sum, so the result stays in [0, 1] on feasible pairs.
    """
    total = sum(w for w, _ in terms)
    fused = np.zeros(feasible.shape)
    for w, sim in terms:
        fused += (w / total) * sim
    return np.where(feasible, fused, INFEASIBLE)


def assign(similarity: np.ndarray, threshold: float) -> Assignment:
    """Optimal one-to-one assignment maximising the summed similarity; pairs below ``threshold`` rejected.

    Infeasible (``-inf``) or below-threshold pairs never match: they cost more than any set of acceptable
    pairs can gain, so the solver first maximises the number of acceptable matches, then their similarity.
    """
    n, m = similarity.shape
    ok = similarity >= threshold
    matches = np.zeros((0, 2), dtype=np.int64)
    if ok.any():
        cost = np.where(ok, -similarity, 1e6)
        r, c = linear_sum_assignment(cost)
        keep = ok[r, c]
        matches = np.stack([r[keep], c[keep]], axis=1).astype(np.int64)
    return Assignment(matches, _unmatched(n, matches[:, 0]), _unmatched(m, matches[:, 1]))


def _unmatched(size: int, matched: np.ndarray) -> np.ndarray:
    free = np.ones(size, dtype=bool)
    free[matched] = False
    return np.flatnonzero(free)


def by_iou(track_boxes: np.ndarray, det_boxes: np.ndarray, min_iou: float) -> Assignment:
    """Assignment of tlwh track boxes (N, 4) to detection boxes (M, 4) by their IoU alone, pairs under
    ``min_iou`` never matching."""
    iou = iou_matrix(track_boxes, det_boxes)
    return assign(np.where(iou >= min_iou, iou, INFEASIBLE), min_iou)
