"""Shared pieces of the peer trackers: the output record, IoU and a thresholded linear assignment.

Boxes are float64 (N, 4) tlwh = (x_left, y_top, width, height) in pixels.
"""
from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from stmot_ros.core.detection import iou_matrix

__all__ = ["PeerOutput", "iou_matrix", "assign", "rows_from_outputs"]

Frame = tuple[np.ndarray, np.ndarray]  # (boxes (N, 4) tlwh px, scores (N,) as given to the peer)


@dataclass(frozen=True)
class PeerOutput:
    """One reported track in one frame: ``track_id`` (>= 1), ``box`` (4,) tlwh pixels, ``score`` (as given)."""

    track_id: int
    box: np.ndarray
    score: float


def assign(cost: np.ndarray, max_cost: float) -> tuple[list[tuple[int, int]], np.ndarray, np.ndarray]:
    """Minimum-cost matching of rows to columns where only pairs with ``cost <= max_cost`` may match.

    Solved exactly by the Hungarian method (scipy) on the matrix augmented with one "stay unmatched" dummy per
    row and per column, each costing ``max_cost / 2`` -- so a pair is matched only when that is cheaper than
    leaving both ends unmatched. Returns (matches [(row, col)], unmatched rows, unmatched cols).
    """
    n, m = cost.shape
    if n == 0 or m == 0:
        return [], np.arange(n), np.arange(m)
    big = 1e6 + 10.0 * max(float(np.abs(cost).max()), abs(max_cost))
    full = np.full((n + m, m + n), big)
    full[:n, :m] = np.where(cost <= max_cost, cost, big)
    full[:n, m:][np.diag_indices(n)] = max_cost / 2.0
    full[n:, :m][np.diag_indices(m)] = max_cost / 2.0
    full[n:, m:] = 0.0
    rows, cols = linear_sum_assignment(full)
    matches = [(int(r), int(c)) for r, c in zip(rows, cols) if r < n and c < m and cost[r, c] <= max_cost]
    mr = {r for r, _ in matches}
    mc = {c for _, c in matches}
    return (matches, np.array([r for r in range(n) if r not in mr], dtype=np.int64),
            np.array([c for c in range(m) if c not in mc], dtype=np.int64))


def rows_from_outputs(outputs: Iterable[list[PeerOutput]], first_frame: int = 1) -> np.ndarray:
    """MOTChallenge rows (K, 7) ``frame, id, x, y, w, h, score`` from per-frame output lists."""
    rows = [(f, o.track_id, *o.box, o.score) for f, outs in enumerate(outputs, start=first_frame) for o in outs]
    return np.array(rows, dtype=np.float64).reshape(-1, 7)
