"""The fused similarity of tracks and detections, by hand: IoU and rescaled colour cosine, the search circle."""
from __future__ import annotations

import numpy as np

from stmot_ros.core.config import preset
from stmot_ros.core.similarity import fused_similarity

CFG = preset("default")  # motion 0.65, spatial 0.35, spatial_floor 0.9, search radius 1.5 heights when seen
MEAN = np.array([[50.0, 50.0, 20.0, 40.0, 0, 0, 0, 0]])  # centre (50, 50), 20 x 40
PRED = np.array([[40.0, 30.0, 20.0, 40.0]])
DETS = np.array([[45.0, 30.0, 20.0, 40.0],    # shifted 5 px: IoU 600 / 1000 = 0.6
                 [190.0, 30.0, 20.0, 40.0]])  # centre 150 px away, outside the 60 px circle


def test_motion_and_colour_fused_inside_the_circle() -> None:
    spatial = (np.array([[1.0, 0.0]]), np.array([[0.98, np.sqrt(1 - 0.98**2)], [1.0, 0.0]]), np.ones(2))
    sim = fused_similarity(CFG, MEAN, PRED, np.zeros(1), DETS, spatial)
    # cosine 0.98 -> (0.98 - 0.9) / 0.1 = 0.8; 0.65 * 0.6 + 0.35 * 0.8 = 0.67
    assert np.isclose(sim[0, 0], 0.67) and sim[0, 1] == -np.inf


def test_without_features_the_motion_term_alone_and_without_any_term_the_circle() -> None:
    assert np.isclose(fused_similarity(CFG, MEAN, PRED, np.zeros(1), DETS)[0, 0], 0.6)
    circle = fused_similarity(CFG.replace(motion=False), MEAN, PRED, np.zeros(1), DETS)
    assert circle[0, 0] == 1.0 and circle[0, 1] == -np.inf


def test_the_circle_grows_with_the_misses_up_to_its_cap() -> None:
    """Radius (1.5 + 0.25 N) heights, capped at 3: after 10 misses 3 x 40 = 120 px, short of the far detection's
    150; with the cap at 4, 160 px takes it in."""
    assert fused_similarity(CFG, MEAN, PRED, np.array([10.0]), DETS)[0, 1] == -np.inf
    wide = CFG.replace(search_radius_max=4.0)
    assert fused_similarity(wide, MEAN, PRED, np.array([10.0]), DETS)[0, 1] == 0.0  # feasible, IoU 0
    assert fused_similarity(wide, MEAN, PRED, np.array([6.0]), DETS)[0, 1] == -np.inf  # 3 heights: 120 px


def test_no_tracks_or_no_detections() -> None:
    assert fused_similarity(CFG, np.zeros((0, 8)), np.zeros((0, 4)), np.zeros(0), DETS).shape == (0, 2)
    assert fused_similarity(CFG, MEAN, PRED, np.zeros(1), np.zeros((0, 4))).shape == (1, 0)


def test_the_temporal_term_joins_with_its_weight() -> None:
    """Eq. 6: HOF models equal to the detection's give 1, so (0.65 * 0.6 + 0.1 * 1) / 0.75; a uniform model
    against a one-bin HOF, Hellinger d^2 = 1 - sqrt(1/8), gives exp(-d^2 / (2 sigma^2)) with hof_sigma 0.5."""
    uniform, peak = np.full((1, 8), 1 / 8), np.eye(8)[:1]
    cfg = CFG.replace(temporal=True)
    sim = fused_similarity(cfg, MEAN, PRED, np.zeros(1), DETS, temporal=(uniform, np.vstack([uniform, peak])))
    assert np.isclose(sim[0, 0], (0.65 * 0.6 + 0.1) / 0.75)
    apart = fused_similarity(cfg.replace(motion=False), MEAN, PRED, np.zeros(1), DETS[:1],
                             temporal=(uniform, peak))
    assert np.isclose(apart[0, 0], np.exp(-(1 - np.sqrt(1 / 8)) / (2 * 0.25)))
    assert np.isclose(fused_similarity(CFG, MEAN, PRED, np.zeros(1), DETS, temporal=(uniform, uniform))[0, 0],
                      0.6)  # temporal off in the config: the features are not used
