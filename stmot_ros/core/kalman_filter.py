"""Step 3, Kalman prediction: a constant-velocity filter on boxes, with no per-track state.

State (8): centre x, centre y, width, height (pixels) and their velocities (pixels per frame). Measurement (4):
centre x, centre y, width, height. Process and measurement noise are proportional to the box height (as in
DeepSORT), so one setting serves near and far objects. The measured size may have a noise of its own
(``std_measurement_size``; the tracker uses it while the camera stands still), since a detector may place a
box's centre more steadily than its extent. All functions take and return arrays and are batched over a
leading track axis: ``mean`` (N, 8), ``cov`` (N, 8, 8); tracks own their state.

The paper says only "Kalman filter predicts location"; choosing (w, h) rather than SORT's (area, aspect) keeps
the update linear in what the detector measures.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

NDIM = 4


def _transition() -> np.ndarray:
    f = np.eye(2 * NDIM)
    f[:NDIM, NDIM:] = np.eye(NDIM)
    return f


_F = _transition()
_H = np.eye(NDIM, 2 * NDIM)


@dataclass(frozen=True)
class KalmanParams:
    """Noise scales as fractions of the box height (position/size, velocity per frame, measured centre,
    measured width and height; the last defaults to the centre's)."""

    std_position: float
    std_velocity: float
    std_measurement: float
    std_measurement_size: float | None = None


def tlwh_to_xywh(boxes: np.ndarray) -> np.ndarray:
    """(N, 4) tlwh -> (N, 4) centre x, centre y, width, height."""
    out = np.array(boxes, dtype=np.float64, copy=True)
    out[:, :2] += out[:, 2:] / 2.0
    return out


def xywh_to_tlwh(boxes: np.ndarray) -> np.ndarray:
    """(N, 4) centre x, centre y, width, height -> (N, 4) tlwh."""
    out = np.array(boxes, dtype=np.float64, copy=True)
    out[:, :2] -= out[:, 2:] / 2.0
    return out


def _scaled_std(heights: np.ndarray, pos: float, vel: float) -> np.ndarray:
    """(N, 8) standard deviations: ``pos * h`` for x, y, w, h and ``vel * h`` for their velocities."""
    return heights[:, None] * np.array([pos] * NDIM + [vel] * NDIM)


def initiate(measurements: np.ndarray, p: KalmanParams) -> tuple[np.ndarray, np.ndarray]:
    """New states from (N, 4) xywh measurements: zero velocity, variance 2*std_position^2 / 10*std_velocity^2."""
    n = len(measurements)
    mean = np.zeros((n, 2 * NDIM))
    mean[:, :NDIM] = measurements
    std = _scaled_std(measurements[:, 3], 2.0 * p.std_position, 10.0 * p.std_velocity)
    cov = np.zeros((n, 2 * NDIM, 2 * NDIM))
    idx = np.arange(2 * NDIM)
    cov[:, idx, idx] = std**2
    return mean, cov


def predict(mean: np.ndarray, cov: np.ndarray, p: KalmanParams) -> tuple[np.ndarray, np.ndarray]:
    """One frame ahead: ``x' = F x``, ``P' = F P F^T + Q`` with Q diagonal, scaled by the current height."""
    std = _scaled_std(mean[:, 3], p.std_position, p.std_velocity)
    new_mean = mean @ _F.T
    new_cov = _F @ cov @ _F.T
    idx = np.arange(2 * NDIM)
    new_cov[:, idx, idx] += std**2
    # keep sizes positive: a shrinking box must not turn inside out during a long prediction
    new_mean[:, 2:NDIM] = np.maximum(new_mean[:, 2:NDIM], 1.0)
    return new_mean, new_cov


def project(mean: np.ndarray, cov: np.ndarray, p: KalmanParams) -> tuple[np.ndarray, np.ndarray]:
    """Measurement-space mean (N, 4) and covariance (N, 4, 4) = H P H^T + R."""
    size = p.std_measurement if p.std_measurement_size is None else p.std_measurement_size
    std = mean[:, 3:4] * np.array([[p.std_measurement, p.std_measurement, size, size]])
    s = cov[:, :NDIM, :NDIM].copy()
    idx = np.arange(NDIM)
    s[:, idx, idx] += std**2
    return mean[:, :NDIM].copy(), s


def update(mean: np.ndarray, cov: np.ndarray, measurements: np.ndarray,
           p: KalmanParams) -> tuple[np.ndarray, np.ndarray]:
    """Correct (N, 8) states with (N, 4) xywh measurements: standard Kalman gain ``K = P H^T S^-1``."""
    z_mean, s = project(mean, cov, p)
    pht = cov[:, :, :NDIM]                          # P H^T, (N, 8, 4)
    gain = np.linalg.solve(s, np.swapaxes(pht, 1, 2))  # S^-1 H P  -> (N, 4, 8)
    gain = np.swapaxes(gain, 1, 2)                  # K, (N, 8, 4)
    innovation = measurements - z_mean
    new_mean = mean + (gain @ innovation[:, :, None])[:, :, 0]
    new_cov = cov - gain @ s @ np.swapaxes(gain, 1, 2)
    return new_mean, new_cov
