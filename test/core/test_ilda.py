"""Tests of stmot_ros.core.ilda.IncrementalLDA against batch LDA computed from the definitions."""
from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from stmot_ros.core.ilda import IncrementalLDA, ILDAError


def batch_stats(labels: np.ndarray, X: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Global mean, S_w and S_b straight from the definitions."""
    m = X.mean(axis=0)
    d = X.shape[1]
    s_w, s_b = np.zeros((d, d)), np.zeros((d, d))
    for c in np.unique(labels):
        xc = X[labels == c]
        mc = xc.mean(axis=0)
        s_w += (xc - mc).T @ (xc - mc)
        s_b += len(xc) * np.outer(mc - m, mc - m)
    return m, s_w, s_b


def clusters(rng: np.random.Generator, n_classes: int, dim: int, per_class: int, spread: float = 3.0):
    centres = rng.normal(0.0, spread, (n_classes, dim))
    labels = np.repeat(np.arange(n_classes) * 7 + 3, per_class)  # arbitrary track ids
    X = np.repeat(centres, per_class, axis=0) + rng.normal(0.0, 1.0, (len(labels), dim)) * rng.uniform(0.5, 2, dim)
    order = rng.permutation(len(labels))
    return labels[order], X[order]


def assert_same_stats(model: IncrementalLDA, labels: np.ndarray, X: np.ndarray) -> None:
    m, s_w, s_b = batch_stats(labels, X)
    assert model.count == len(X)
    assert set(model.classes) == set(np.unique(labels).tolist())
    np.testing.assert_allclose(model.mean, m, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(model.within_scatter, s_w, rtol=1e-10, atol=1e-9)
    np.testing.assert_allclose(model.between_scatter(), s_b, rtol=1e-10, atol=1e-9)
    for c, st in model.classes.items():
        xc = X[labels == c]
        assert st.count == len(xc)
        np.testing.assert_allclose(st.mean, xc.mean(axis=0), rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(st.scatter, (xc - xc.mean(0)).T @ (xc - xc.mean(0)), rtol=1e-10, atol=1e-9)


def test_incremental_stats_equal_batch_in_random_order():
    rng = np.random.default_rng(0)
    labels, X = clusters(rng, 6, 5, 40)
    model = IncrementalLDA(5, 3, 0.1)
    for label, x in zip(labels, X):
        model.update(int(label), x)
    assert_same_stats(model, labels, X)
    other = IncrementalLDA(5, 3, 0.1)
    other.update_many(labels, X)
    np.testing.assert_array_equal(other.within_scatter, model.within_scatter)


def test_solved_subspace_equals_batch_generalised_eigh():
    rng = np.random.default_rng(1)
    dim, k, reg = 8, 4, 0.05
    labels, X = clusters(rng, 7, dim, 30)
    model = IncrementalLDA(dim, k, reg)
    model.update_many(labels, X)
    model.solve()
    _, s_w, s_b = batch_stats(labels, X)
    lhs = s_w + reg * (np.trace(s_w) / dim + 1e-12) * np.eye(dim)
    lam, vec = scipy.linalg.eigh(s_b, lhs)
    lam, vec = lam[::-1][:k], vec[:, ::-1][:, :k]
    W = model.projection
    assert W.shape == (dim, k)
    np.testing.assert_allclose(model.eigenvalues, lam, rtol=1e-8)
    cos = np.abs(np.sum(W * vec, axis=0)) / (np.linalg.norm(W, axis=0) * np.linalg.norm(vec, axis=0))
    np.testing.assert_allclose(cos, 1.0, atol=1e-8)
    np.testing.assert_allclose(W.T @ lhs @ W, np.eye(k), atol=1e-8)  # same (S_w + rI)-normalisation as eigh
    np.testing.assert_allclose(model.transform(X[:3]), X[:3] @ W)


def test_top_direction_matches_textbook_lda_without_regularization():
    rng = np.random.default_rng(2)
    labels, X = clusters(rng, 3, 4, 200)
    model = IncrementalLDA(4, 2, regularization=0.0)
    model.update_many(labels, X)
    model.solve()
    _, s_w, s_b = batch_stats(labels, X)
    lam, vec = np.linalg.eig(np.linalg.solve(s_w, s_b))  # eigenvectors of S_w^-1 S_b
    order = np.argsort(-lam.real)
    top = vec[:, order[0]].real
    w0 = model.projection[:, 0]
    assert abs(w0 @ top) / (np.linalg.norm(w0) * np.linalg.norm(top)) == pytest.approx(1.0, abs=1e-9)
    np.testing.assert_allclose(model.eigenvalues, lam.real[order[:2]], rtol=1e-8)


def test_remove_class_restores_the_stats_of_never_having_added_it():
    rng = np.random.default_rng(3)
    labels, X = clusters(rng, 5, 6, 25)
    gone = int(labels[0])
    model = IncrementalLDA(6, 3, 0.1)
    model.update_many(labels, X)
    model.remove_class(gone)
    model.remove_class(12345)  # unknown label: no-op
    keep = labels != gone
    never = IncrementalLDA(6, 3, 0.1)
    never.update_many(labels[keep], X[keep])
    assert model.count == never.count and set(model.classes) == set(never.classes)
    np.testing.assert_allclose(model.mean, never.mean, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(model.within_scatter, never.within_scatter, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(model.between_scatter(), never.between_scatter(), rtol=1e-12, atol=1e-12)
    assert_same_stats(model, labels[keep], X[keep])
    model.solve()
    never.solve()
    np.testing.assert_allclose(model.eigenvalues, never.eigenvalues, rtol=1e-9)
    np.testing.assert_allclose(np.abs(model.projection), np.abs(never.projection), rtol=1e-7, atol=1e-10)


def test_all_classes_removed_and_readded():
    model = IncrementalLDA(3, 2, 0.1)
    model.update(1, np.array([1.0, 2.0, 3.0]))
    model.update(2, np.array([0.0, 2.0, 1.0]))
    model.remove_class(1)
    model.remove_class(2)
    assert model.count == 0 and not model.mean.any() and not model.within_scatter.any()
    model.update(5, np.array([4.0, 4.0, 4.0]))
    np.testing.assert_allclose(model.mean, [4.0, 4.0, 4.0])


def test_fewer_than_two_classes_gives_no_projection():
    model = IncrementalLDA(4, 2, 0.1)
    model.solve()
    assert model.projection is None and model.eigenvalues is None
    np.testing.assert_array_equal(model.feature_weights(), np.ones(4))
    rng = np.random.default_rng(4)
    for x in rng.normal(size=(10, 4)):
        model.update(7, x)
    model.solve()
    assert model.projection is None
    np.testing.assert_array_equal(model.feature_weights(beta=0.5), np.ones(4))
    with pytest.raises(ILDAError):
        model.transform(np.ones((2, 4)))
    model.update(8, np.ones(4))
    model.solve()
    assert model.projection.shape == (4, 1)  # k <= C - 1
    model.remove_class(8)
    model.solve()
    assert model.projection is None


def test_two_separable_clusters_align_with_the_mean_difference():
    rng = np.random.default_rng(5)
    dim = 6
    direction = np.array([1.0, -2.0, 0.0, 0.5, 0.0, 0.0])
    a = rng.normal(0.0, 1.0, (300, dim))
    b = rng.normal(0.0, 1.0, (300, dim)) + 4.0 * direction / np.linalg.norm(direction)
    model = IncrementalLDA(dim, 4, 0.01)
    model.update_many(np.r_[np.zeros(300, int), np.ones(300, int)], np.vstack([a, b]))
    model.solve()
    assert model.projection.shape == (dim, 1)
    w = model.projection[:, 0]
    diff = b.mean(0) - a.mean(0)
    assert abs(w @ diff) / (np.linalg.norm(w) * np.linalg.norm(diff)) > 0.99
    weights = model.feature_weights()
    assert weights.mean() == pytest.approx(1.0)
    assert weights[1] > weights[0] > weights[3] > max(weights[[2, 4, 5]])  # the discriminative dimensions


def test_feature_weights_definition_and_blend():
    rng = np.random.default_rng(6)
    labels, X = clusters(rng, 5, 7, 20)
    model = IncrementalLDA(7, 3, 0.1)
    model.update_many(labels, X)
    model.solve()
    W, lam = model.projection, model.eigenvalues
    raw = np.sqrt((W ** 2 * lam).sum(axis=1))
    w1 = model.feature_weights()
    assert w1.dtype == np.float64 and w1.shape == (7,)
    np.testing.assert_allclose(w1, raw / raw.mean())
    np.testing.assert_array_equal(model.feature_weights(beta=0.0), np.ones(7))
    np.testing.assert_allclose(model.feature_weights(beta=0.3), 0.7 + 0.3 * w1)
    assert model.feature_weights(beta=0.3).mean() == pytest.approx(1.0)


def test_histogram_features_with_singular_within_scatter():
    rng = np.random.default_rng(7)
    X = rng.dirichlet(np.ones(10), size=12)  # rows sum to 1: S_w is singular along (1, ..., 1)
    labels = np.arange(12) % 4
    for reg in (0.0, 0.1):
        model = IncrementalLDA(10, 3, reg)
        model.update_many(labels, X)
        model.solve()
        assert np.isfinite(model.projection).all() and model.projection.shape == (10, 3)
        assert np.isfinite(model.feature_weights()).all()


def test_max_classes_evicts_the_least_recently_updated():
    rng = np.random.default_rng(8)
    model = IncrementalLDA(3, 2, 0.1, max_classes=2)
    xs = rng.normal(size=(6, 3))
    model.update(1, xs[0])
    model.update(2, xs[1])
    model.update(1, xs[2])
    model.update(3, xs[3])  # evicts 2, the stalest
    assert set(model.classes) == {1, 3}
    never = IncrementalLDA(3, 2, 0.1)
    never.update_many([1, 1, 3], xs[[0, 2, 3]])
    np.testing.assert_allclose(model.within_scatter, never.within_scatter, atol=1e-14)
    np.testing.assert_allclose(model.mean, never.mean, atol=1e-14)


def test_bad_arguments_raise():
    with pytest.raises(ILDAError):
        IncrementalLDA(0, 2, 0.1)
    with pytest.raises(ILDAError):
        IncrementalLDA(4, 2, -1.0)
    model = IncrementalLDA(4, 2, 0.1)
    with pytest.raises(ILDAError):
        model.update(1, np.ones(3))
    with pytest.raises(ILDAError):
        model.update(1, np.array([1.0, np.nan, 0.0, 0.0]))
    with pytest.raises(ILDAError):
        model.update_many([1, 2], np.ones((3, 4)))
