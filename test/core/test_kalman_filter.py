"""Kalman predict/update against the textbook formulas, computed by hand with dense matrices."""
from __future__ import annotations

import numpy as np

from stmot_ros.core import kalman_filter as kf

P = kf.KalmanParams(std_position=0.05, std_velocity=0.01, std_measurement=0.1)


def test_box_conversions_round_trip() -> None:
    tlwh = np.array([[10.0, 20.0, 30.0, 60.0]])
    xywh = kf.tlwh_to_xywh(tlwh)
    assert np.allclose(xywh, [[25.0, 50.0, 30.0, 60.0]])
    assert np.allclose(kf.xywh_to_tlwh(xywh), tlwh)


def test_initiate_zero_velocity_and_height_scaled_variance() -> None:
    mean, cov = kf.initiate(np.array([[100.0, 50.0, 20.0, 40.0]]), P)
    assert np.allclose(mean[0], [100, 50, 20, 40, 0, 0, 0, 0])
    expected = [(2 * 0.05 * 40) ** 2] * 4 + [(10 * 0.01 * 40) ** 2] * 4
    assert np.allclose(np.diag(cov[0]), expected)


def test_predict_matches_formula() -> None:
    rng = np.random.default_rng(0)
    mean = np.array([[100.0, 50.0, 20.0, 40.0, 2.0, -1.0, 0.5, 0.2]])
    a = rng.normal(size=(8, 8))
    cov = (a @ a.T)[None]
    f = np.eye(8)
    f[:4, 4:] = np.eye(4)
    h = mean[0, 3]
    q = np.diag([(0.05 * h) ** 2] * 4 + [(0.01 * h) ** 2] * 4)
    new_mean, new_cov = kf.predict(mean, cov, P)
    assert np.allclose(new_mean[0], f @ mean[0])
    assert np.allclose(new_cov[0], f @ cov[0] @ f.T + q)


def test_update_matches_formula() -> None:
    rng = np.random.default_rng(1)
    mean = np.array([[100.0, 50.0, 20.0, 40.0, 2.0, -1.0, 0.5, 0.2]])
    a = rng.normal(size=(8, 8))
    cov = (a @ a.T + 8 * np.eye(8))[None]
    z = np.array([[103.0, 49.0, 21.0, 41.0]])
    hm = np.eye(4, 8)
    r = np.diag([(0.1 * 40.0) ** 2] * 4)
    s = hm @ cov[0] @ hm.T + r
    k = cov[0] @ hm.T @ np.linalg.inv(s)
    exp_mean = mean[0] + k @ (z[0] - hm @ mean[0])
    exp_cov = (np.eye(8) - k @ hm) @ cov[0]
    new_mean, new_cov = kf.update(mean, cov, z, P)
    assert np.allclose(new_mean[0], exp_mean)
    assert np.allclose(new_cov[0], exp_cov)


def test_the_measured_size_has_its_own_noise() -> None:
    """R = diag((0.1 h)^2, (0.1 h)^2, (0.3 h)^2, (0.3 h)^2) with std_measurement_size 0.3: S = P + R, and the
    update moves the size by the smaller gain it gives."""
    p = kf.KalmanParams(std_position=0.05, std_velocity=0.01, std_measurement=0.1, std_measurement_size=0.3)
    mean = np.array([[100.0, 50.0, 20.0, 40.0, 0.0, 0.0, 0.0, 0.0]])
    cov = (np.eye(8) * 16.0)[None]
    z_mean, s = kf.project(mean, cov, p)
    assert np.allclose(z_mean[0], [100, 50, 20, 40])
    assert np.allclose(np.diag(s[0]), [16 + 16, 16 + 16, 16 + 144, 16 + 144])
    new_mean, _ = kf.update(mean, cov, np.array([[104.0, 50.0, 24.0, 44.0]]), p)
    # gains 16 / 32 for the centre, 16 / 160 for the size
    assert np.allclose(new_mean[0, :4], [102.0, 50.0, 20.4, 40.4])
    same, _ = kf.update(mean, cov, np.array([[104.0, 50.0, 24.0, 44.0]]),
                        kf.KalmanParams(0.05, 0.01, 0.1, std_measurement_size=0.1))
    assert np.allclose(same[0, :4], [102.0, 50.0, 22.0, 42.0])  # as without its own size noise
    plain, _ = kf.update(mean, cov, np.array([[104.0, 50.0, 24.0, 44.0]]), P)
    assert np.allclose(plain, same)


def test_batched_equals_one_by_one() -> None:
    means = np.array([[10.0, 10, 5, 10, 1, 0, 0, 0], [50.0, 80, 20, 40, 0, 2, 0, 0]])
    covs = np.stack([np.eye(8) * 3, np.eye(8) * 7])
    bm, bc = kf.predict(means, covs, P)
    for i in range(2):
        m, c = kf.predict(means[i:i + 1], covs[i:i + 1], P)
        assert np.allclose(bm[i], m[0]) and np.allclose(bc[i], c[0])


def test_constant_velocity_is_tracked() -> None:
    mean, cov = kf.initiate(np.array([[0.0, 0.0, 10.0, 20.0]]), P)
    for k in range(1, 30):
        mean, cov = kf.predict(mean, cov, P)
        mean, cov = kf.update(mean, cov, np.array([[3.0 * k, 0.0, 10.0, 20.0]]), P)
    assert abs(mean[0, 4] - 3.0) < 0.1
