"""Step 7, fusion and assignment: pure functions over similarity matrices.

Similarities are (tracks N, detections M) arrays in [0, 1]. :func:`fuse` takes their weighted mean, with pairs
outside the search area made infeasible (``-inf``); :func:`assign` runs the Hungarian algorithm
(``scipy.optimize.linear_sum_assignment``, maximising total similarity over feasible pairs) and rejects pairs
below the threshold given (the tracker's ``association_rule`` says which: the paper's rule assigns every feasible
pair and lets the threshold decide only the model update, docs/fidelity.md). Results are returned as matches
plus the unmatched on both sides.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

INFEASIBLE = -np.inf


@dataclass(frozen=True)
class Assignment:
    """``matches`` (K, 2) int rows of (track index, detection index); the rest unmatched, ascending."""

    matches: np.ndarray
    unmatched_tracks: np.ndarray
    unmatched_detections: np.ndarray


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
