"""Incremental Linear Discriminant Analysis (ILDA) over the appearance features of tracked objects.

The tracker feeds every matched track's feature vector (e.g. a colour histogram from
:func:`stmot_ros.core.appearance.color_histograms`) with the track id as class label. The class keeps
exact sufficient statistics, updated one sample at a time (Welford rank-1 updates, float64):

* per class c: count n_c, mean m_c (D,), within-class scatter S_c = sum_i (x_i - m_c)(x_i - m_c)^T (D, D);
* globally: count n, mean m, and S_w = sum_c S_c as a running sum;
* S_b = sum_c n_c (m_c - m)(m_c - m)^T is rebuilt from the class statistics in :meth:`IncrementalLDA.solve`.

``solve`` finds the projection W (D, k), k <= min(n_components, C - 1, D), of the generalised symmetric
eigenproblem S_b w = lambda (S_w + r I) w with ridge r = regularization * (trace(S_w) / D + eps); W is
normalised so that W^T (S_w + r I) W = I, columns ordered by decreasing lambda. L1-normalised histograms
sum to a constant, so S_w is singular along (1, ..., 1): use ``regularization > 0`` for them.

``feature_weights`` turns W into per-dimension weights w_d = sqrt(sum_j lambda_j W_dj^2), normalised to mean
1 (the per-dimension energy of the discriminant subspace, each direction weighted by its Fisher ratio); the
tracker multiplies them into the histograms before the cosine (paper: "the projection vector is weighted
with the colour histogram of the area"). ``beta`` mixes them with 1: w' = (1 - beta) + beta * w, so beta = 0
disables the weighting and beta = 1 uses it fully; mixing keeps the mean at 1.

Readings of the paper (docs/fidelity.md): the LDA classes are the tracks, and "weighted with the projection
vector" is this diagonal form, not a comparison in the projected subspace (MOTA 18.2 against 21.9 there).

The defaults (beta 0.5, regularization 0.01-0.1, n_components >= 8) were chosen on MOT15 by how well the
weighted cosine separates same- from different-id pairs; the figures, and the costs of update, solve and
feature_weights, are in docs/performance.md. The matrices are tiny, so BLAS threads only add latency: the entry
points run BLAS single-threaded (:func:`stmot_ros.runtime.single_threaded_blas`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from stmot_ros.errors import StmotError

_EPS = 1e-12


class ILDAError(StmotError, ValueError):
    """An argument of :class:`IncrementalLDA` has the wrong shape or value."""


@dataclass
class ClassStats:
    """Sufficient statistics of one class (track): count, mean (D,) and scatter (D, D), float64."""

    count: int
    mean: np.ndarray
    scatter: np.ndarray
    last_update: int = 0


class IncrementalLDA:
    """Exact incremental LDA statistics with an on-demand solved discriminant projection.

    Args:
        dim: feature length D.
        n_components: largest number k of discriminant directions kept (k is also capped by C - 1 and D).
        regularization: ridge factor r of S_w + r * (trace(S_w) / D + eps) * I (dimensionless, >= 0).
        max_classes: optional cap on the number of classes; adding a new label beyond it first removes the
            least recently updated class (exactly, as :meth:`remove_class`). None = unbounded.
    """

    def __init__(self, dim: int, n_components: int = 8, regularization: float = 0.1,
                 max_classes: int | None = None) -> None:
        if dim < 1 or n_components < 1 or regularization < 0 or (max_classes is not None and max_classes < 2):
            raise ILDAError(f"IncrementalLDA: need dim >= 1, n_components >= 1, regularization >= 0, "
                            f"max_classes None or >= 2; got {dim}, {n_components}, {regularization}, {max_classes}")
        self.dim = int(dim)
        self.n_components = int(n_components)
        self.regularization = float(regularization)
        self.max_classes = max_classes
        self.classes: dict[int, ClassStats] = {}
        self.count = 0
        self.mean = np.zeros(self.dim)
        self.within_scatter = np.zeros((self.dim, self.dim))
        self._tick = 0
        self._w: np.ndarray | None = None
        self._eigenvalues: np.ndarray | None = None

    # ------------------------------------------------------------------ statistics
    def update(self, label: int, x: np.ndarray) -> None:
        """Add one sample x (D,) of class ``label`` (a track id)."""
        x = np.asarray(x, dtype=np.float64)
        if x.shape != (self.dim,) or not np.isfinite(x).all():
            raise ILDAError(f"IncrementalLDA.update: x must be finite with shape ({self.dim},), got {x.shape}")
        label = int(label)
        self._tick += 1
        stats = self.classes.get(label)
        if stats is None:
            if self.max_classes is not None and len(self.classes) >= self.max_classes:
                self.remove_class(min(self.classes, key=lambda c: self.classes[c].last_update))
            stats = ClassStats(0, np.zeros(self.dim), np.zeros((self.dim, self.dim)))
            self.classes[label] = stats
        stats.count += 1
        stats.last_update = self._tick
        delta_old = x - stats.mean
        stats.mean += delta_old / stats.count
        # (x - m_old)(x - m_new)^T = (1 - 1/n) d d^T with d = x - m_old: written so it stays exactly symmetric
        rank1 = ((stats.count - 1) / stats.count) * np.outer(delta_old, delta_old)
        stats.scatter += rank1
        self.within_scatter += rank1
        self.count += 1
        self.mean += (x - self.mean) / self.count

    def update_many(self, labels: np.ndarray, X: np.ndarray) -> None:
        """Add samples X (N, D) with labels (N,), in row order (same result as N calls of :meth:`update`)."""
        labels = np.asarray(labels).reshape(-1)
        X = np.asarray(X, dtype=np.float64)
        if X.ndim != 2 or len(X) != len(labels):
            raise ILDAError(f"IncrementalLDA.update_many: X (N, D) and labels (N,) must match, got {X.shape} "
                            f"and {labels.shape}")
        for label, x in zip(labels, X):
            self.update(int(label), x)

    def remove_class(self, label: int) -> None:
        """Forget class ``label`` (a dead track) entirely; unknown labels are ignored.

        The global count, mean and S_w are recomputed from the remaining classes (O(C D^2)), so they equal
        the statistics of never having added the class up to float summation order, and no rounding drift
        accumulates as tracks come and go."""
        if self.classes.pop(int(label), None) is None:
            return
        self.count = sum(s.count for s in self.classes.values())
        self.mean = np.zeros(self.dim)
        self.within_scatter = np.zeros((self.dim, self.dim))
        for s in self.classes.values():
            self.mean += (s.count / self.count) * s.mean
            self.within_scatter += s.scatter

    def _weighted_centred_means(self) -> np.ndarray:
        """B (C, D) with rows sqrt(n_c) (m_c - m), so that S_b = B^T B."""
        counts = np.array([s.count for s in self.classes.values()], dtype=np.float64)
        return (np.stack([s.mean for s in self.classes.values()]) - self.mean) * np.sqrt(counts)[:, None]

    def between_scatter(self) -> np.ndarray:
        """S_b = sum_c n_c (m_c - m)(m_c - m)^T, (D, D) float64, from the current class statistics."""
        if not self.classes:
            return np.zeros((self.dim, self.dim))
        b = self._weighted_centred_means()
        return b.T @ b

    def ridge(self) -> float:
        """The ridge r = regularization * (trace(S_w) / D + eps) added to S_w's diagonal by :meth:`solve`."""
        return self.regularization * (float(np.trace(self.within_scatter)) / self.dim + _EPS)

    # ------------------------------------------------------------------ projection
    def solve(self) -> None:
        """Re-solve W from the statistics; with fewer than 2 classes W (and the eigenvalues) become None.

        Solves the same problem as ``scipy.linalg.eigh(S_b, S_w + r I)`` (top k), through that routine's own
        Cholesky reduction S_w + r I = L L^T but exploiting rank(S_b) <= C - 1: with G = L^-1 B^T (D, C),
        L^-1 S_b L^-T = G G^T, so the eigenvalues are the squared singular values of G and W = L^-T U_k.
        Its cost does not depend on k, and it is below that of a full generalised eigh (docs/performance.md).
        If S_w + r I is not positive definite (regularization 0 with too few samples), the smallest ridge
        1e-9 * trace(S_w) / D + eps is used instead."""
        n_classes = len(self.classes)
        k = min(self.n_components, n_classes - 1, self.dim)
        if k < 1:
            self._w, self._eigenvalues = None, None
            return
        eye = np.eye(self.dim)
        try:
            chol = scipy.linalg.cholesky(self.within_scatter + self.ridge() * eye, lower=True, check_finite=False)
        except np.linalg.LinAlgError:
            tiny = 1e-9 * float(np.trace(self.within_scatter)) / self.dim + _EPS
            chol = scipy.linalg.cholesky(self.within_scatter + tiny * eye, lower=True, check_finite=False)
        g = scipy.linalg.solve_triangular(chol, self._weighted_centred_means().T, lower=True, check_finite=False)
        u, sv, _ = scipy.linalg.svd(g, full_matrices=False, check_finite=False)
        self._eigenvalues = sv[:k] ** 2
        self._w = scipy.linalg.solve_triangular(chol.T, u[:, :k], lower=False, check_finite=False)

    @property
    def projection(self) -> np.ndarray | None:
        """W (D, k) float64 from the last :meth:`solve`, columns by decreasing eigenvalue, or None."""
        return self._w

    @property
    def eigenvalues(self) -> np.ndarray | None:
        """Generalised eigenvalues (k,) (Fisher ratios of the columns of W), decreasing, or None."""
        return self._eigenvalues

    def transform(self, X: np.ndarray) -> np.ndarray:
        """X (N, D) or (D,) projected onto the discriminant subspace: X @ W, (N, k) or (k,)."""
        if self._w is None:
            raise ILDAError("IncrementalLDA.transform: no projection (call solve() with >= 2 classes)")
        return np.asarray(X, dtype=np.float64) @ self._w

    def feature_weights(self, beta: float = 1.0) -> np.ndarray:
        """Per-dimension discriminative weights (D,) float64 with mean 1; all ones without a projection.

        w_d = sqrt(sum_j lambda_j W_dj^2) / mean_d(...), then mixed as (1 - beta) + beta * w_d,
        beta in [0, 1] (0 = no weighting)."""
        ones = np.ones(self.dim)
        if self._w is None or self._eigenvalues is None:
            return ones
        w = np.sqrt((self._w ** 2) @ self._eigenvalues)
        mean = w.mean()
        if not np.isfinite(mean) or mean <= 0:
            return ones
        return (1.0 - beta) + beta * (w / mean)
