"""Steps 4-6 scored: the fused similarity of every track to every detection, gated by the search circle.

One (tracks N, detections M) matrix in [0, 1] with infeasible pairs ``-inf`` (:func:`association.fuse`): the
weighted mean of the motion term (IoU of the Kalman-predicted box with the detection, beyond the paper), the
spatial term (the ILDA-weighted colour cosine of eq. 5, rescaled from [``spatial_floor``, 1] to [0, 1] because
histograms of different people are already alike) and the temporal term (eq. 6 on HOFs), each where it is on
and its features exist this frame; with none of them, the search circle alone (every feasible pair 1).
"""
from __future__ import annotations

import numpy as np

from stmot_ros.core.appearance import cosine_similarity
from stmot_ros.core.association import fuse
from stmot_ros.core.config import TrackerConfig
from stmot_ros.core.detection import iou_matrix
from stmot_ros.core.optical_flow import bhattacharyya_similarity
from stmot_ros.core.search_area import in_search_area, search_radii


def fused_similarity(cfg: TrackerConfig, pred_mean: np.ndarray, pred_boxes: np.ndarray, misses: np.ndarray,
                     boxes: np.ndarray, spatial: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
                     temporal: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """(N, M) fused similarity of N tracks to M detections.

    ``pred_mean`` (N, 8) Kalman means (xywh first), ``pred_boxes`` (N, 4) tlwh, ``misses`` (N,) unassociated
    frames before this one (N of eq. 4), ``boxes`` (M, 4) tlwh detections; ``spatial`` (track models (N, D),
    detection histograms (M, D), per-dimension weights (D,)) and ``temporal`` (track HOF models (N, B),
    detection HOFs (M, B)) when those features are available this frame.
    """
    n, m = len(pred_mean), len(boxes)
    if n == 0 or m == 0:
        return np.zeros((n, m))
    centres = boxes[:, :2] + boxes[:, 2:] / 2.0
    radii = search_radii(pred_mean[:, 3], misses, cfg.search_radius_base, cfg.search_radius_growth,
                         cfg.search_radius_max)
    feasible = in_search_area(pred_mean[:, :2], radii, centres)
    terms: list[tuple[float, np.ndarray]] = []
    if cfg.motion:
        terms.append((cfg.weight_motion, iou_matrix(pred_boxes, boxes)))
    if cfg.spatial and spatial is not None:
        models, features, weights = spatial
        cos = cosine_similarity(models, features, weights)
        terms.append((cfg.weight_spatial, np.clip((cos - cfg.spatial_floor) / (1.0 - cfg.spatial_floor), 0, 1)))
    if cfg.temporal and temporal is not None:
        models, features = temporal
        terms.append((cfg.weight_temporal, bhattacharyya_similarity(models, features, cfg.hof_sigma)))
    if not terms:  # features unavailable this frame: fall back to the search circle alone
        terms.append((1.0, np.ones((n, m))))
    return fuse(terms, feasible)
