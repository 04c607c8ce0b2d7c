"""The surface between the grid points: a sparse GP with the height grid as inducing points
(4.12)-(4.13), and the volume's mean and variance (4.14).

- (4.12) the Matern kernel is scikit-learn's :class:`~sklearn.gaussian_process.kernels.Matern`
  (length scale l, smoothness nu), scaled by the prior variance sigma_0^2 of the grid (4.11), and
  zero beyond the cut-off radius gamma l; the pairs within it come from a k-d tree
  (:class:`scipy.spatial.cKDTree`).  Cutting a Matern kernel off abruptly leaves a matrix that is
  not a covariance (on the default 3840-point grid its smallest eigenvalue was -0.75); it is
  multiplied instead by the compactly supported Wendland taper (1 - s/(gamma l))^4_+ (4 s/(gamma l) + 1),
  positive definite in up to three dimensions, so the product stays a covariance (Schur product
  theorem) and is exactly zero beyond gamma l, as the thesis asks.
- (4.13) the GP is over the deviation from the prior mean mu_0 (the thesis's zero-mean GP over
  heights would shrink unseen ground to the floor): Z = mu - mu_0, and the inducing points' variances
  sigma^2 on the diagonal.  With the truncated kernel, a prediction at x_* sees only the inducing
  points within gamma l of it; each prediction conditions on those alone (a local system of some 50
  points, batched), which is what makes the GP sparse here.  Predictions are at the grid's cell
  centres X_* = X.
- (4.14b, c) mu^V = A sum M^f*, (sigma^V)^2 = A^2 sum Sigma^f*, the thesis's sum of the *diagonal*:
  it treats the cells' errors as independent.  :meth:`SparseGP.volume_sd_full` gives instead
  A sqrt(1' Sigma^f* 1) of the *global* GP (every inducing point, one sparse solve), whose covariances
  between cells the diagonal sum leaves out; where cells are unseen its diagonal also differs from
  the local systems'.
- The grid's prior (mu_0, sigma_0^2) enters twice, as the GP's prior and as the "observation" of an
  unseen cell (Z = 0 with variance sigma_0^2): an unseen cell among unseen ones ends with about
  0.23 sigma_0^2, not sigma_0^2.  (4.13) as the thesis writes it does this; it is kept.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import NDArray
from scipy.spatial import cKDTree
from sklearn.gaussian_process.kernels import Matern

FloatArray = NDArray[np.float64]


@dataclass
class GPPrediction:
    mean_m: FloatArray  # M^f* at the grid points
    var_m2: FloatArray  # diag Sigma^f*
    volume_m3: float  # (4.14b)
    volume_sd_m3: float  # sqrt of (4.14c)


class SparseGP:
    """(4.12)-(4.14) over the points of a :class:`~ddtp.drone.fusion.HeightGrid` (cell area ``area_m2``)."""

    def __init__(
        self,
        points_m: FloatArray,
        area_m2: float,
        lengthscale_m: float,
        nu: float,
        cutoff: float,
        prior_mean_m: float,
        prior_sigma_m: float,
    ) -> None:
        self.points = np.asarray(points_m, dtype=float)
        self.area = float(area_m2)
        self.mu0, self.s0 = float(prior_mean_m), float(prior_sigma_m)
        self.kernel = Matern(length_scale=lengthscale_m, nu=nu)
        self.support = float(cutoff) * float(lengthscale_m)
        tree = cKDTree(self.points)
        n = len(self.points)
        dist = tree.sparse_distance_matrix(tree, cutoff * lengthscale_m, output_type="coo_matrix")
        off = dist.row != dist.col  # the diagonal (distance 0) comes as explicit entries: set it once
        vals = self.k(dist.data[off])
        self.K = (sp.coo_matrix((vals, (dist.row[off], dist.col[off])), shape=(n, n)) + self.s0**2 * sp.eye(n)).tocsc()
        # the neighbourhood of each point (itself first), padded to a common length with -1
        neigh = tree.query_ball_point(self.points, r=cutoff * lengthscale_m)
        width = max(len(v) for v in neigh)
        self.nb = np.full((n, width), -1, dtype=np.intp)
        for i, v in enumerate(neigh):
            v = [i] + [j for j in v if j != i]
            self.nb[i, : len(v)] = v
        valid = self.nb >= 0
        safe = np.where(valid, self.nb, 0)
        d_local = np.linalg.norm(self.points[safe][:, :, None, :] - self.points[safe][:, None, :, :], axis=-1)
        self._k_local = np.where(valid[:, :, None] & valid[:, None, :], self.k(d_local), 0.0)
        self._k_star = np.where(
            valid, self.k(np.linalg.norm(self.points[safe] - self.points[:, None, :], axis=-1)), 0.0
        )
        self._valid, self._safe = valid, safe
        self._width = valid.sum(axis=1)  # each neighbourhood's size (the padding comes after it)
        self._last: tuple[FloatArray, FloatArray, FloatArray, FloatArray] | None = (
            None  # inputs and outputs of the last predict
        )

    def k(self, s: FloatArray) -> FloatArray:
        """sigma_0^2 k(s) of (4.12) at distances s (any shape), from scikit-learn's Matern, times the
        Wendland taper of support gamma l."""
        s = np.asarray(s, dtype=float)
        matern = self.kernel(s.reshape(-1, 1), np.zeros((1, 1)))[:, 0].reshape(s.shape)
        r = np.clip(s / self.support, 0.0, 1.0)
        return self.s0**2 * matern * (1.0 - r) ** 4 * (4.0 * r + 1.0)

    def predict(self, mu_m: FloatArray, var_m2: FloatArray) -> GPPrediction:
        """(4.13) at the grid points from the grid's means and variances, and (4.14b, c).

        Incremental: a point's prediction depends only on the means and variances within gamma l of
        it, so only the points whose neighbourhood holds a value that changed since the last call are
        solved again (the rest are the last call's, bit for bit: each local system is solved alone).
        Each local system is solved by :func:`_local_solves`."""
        z = np.asarray(mu_m, dtype=float) - self.mu0
        var = np.asarray(var_m2, dtype=float)
        last = self._last
        if last is None:
            rows = np.arange(len(z))
            mean, v = np.empty(len(z)), np.empty(len(z))
        else:
            changed = (z != last[0]) | (var != last[1])
            rows = np.nonzero(np.any(changed[self._safe] & self._valid, axis=1))[0]
            mean, v = last[2].copy(), last[3].copy()
        _local_solves(rows, self._k_local, self._k_star, self._safe, self._width, z, var, mean, v, self.mu0, self.s0**2)
        self._last = (z.copy(), var.copy(), mean, v)
        return GPPrediction(mean.copy(), v.copy(), float(self.area * mean.sum()), float(self.area * np.sqrt(v.sum())))

    def volume_sd_full(self, var_m2: FloatArray) -> float:
        """A sqrt(1' Sigma^f* 1) with Sigma^f* = K - K (K + diag sigma^2)^-1 K over the whole grid."""
        one_k = np.asarray(self.K @ np.ones(self.K.shape[0])).ravel()
        lu = spla.splu((self.K + sp.diags(np.asarray(var_m2, dtype=float))).tocsc())
        quad = float(one_k.sum() - one_k @ lu.solve(one_k))
        if quad < 0:  # a covariance cannot give this; only rounding could
            raise ArithmeticError(f"1' Sigma^f* 1 = {quad:.3g} < 0: the GP's covariance is not positive semidefinite")
        return float(self.area * np.sqrt(quad))


@numba.njit(cache=True)
def _local_solves(rows, k_local, k_star, nb, width, z, var, mean, v, mu0, s02):  # pragma: no cover - compiled
    """(4.13) at the points ``rows``: with A = K_local + diag(sigma^2) over a point's neighbourhood
    (Cholesky, A = L L') and alpha = A^-1 k_*, the mean mu_0 + alpha' Z and the variance
    sigma_0^2 - alpha' k_*.  Written here, not batched through :func:`numpy.linalg.solve`, because the
    systems are small (about 50 points) and many: numpy's batched LU copies each matrix and factors
    a general one, a compiled Cholesky pass over the rows does neither."""
    w_max = k_local.shape[1]
    L, y = np.empty((w_max, w_max)), np.empty(w_max)
    for r in rows:
        m = width[r]
        for i in range(m):
            for j in range(i + 1):
                acc = k_local[r, i, j] + (var[nb[r, i]] if i == j else 0.0)
                for q in range(j):
                    acc -= L[i, q] * L[j, q]
                L[i, j] = np.sqrt(acc) if i == j else acc / L[j, j]
        for i in range(m):  # L y = k_*
            acc = k_star[r, i]
            for q in range(i):
                acc -= L[i, q] * y[q]
            y[i] = acc / L[i, i]
        for i in range(m - 1, -1, -1):  # L' alpha = y
            acc = y[i]
            for q in range(i + 1, m):
                acc -= L[q, i] * y[q]
            y[i] = acc / L[i, i]
        mz, mk = 0.0, 0.0
        for i in range(m):
            mz += y[i] * z[nb[r, i]]
            mk += y[i] * k_star[r, i]
        mean[r] = mu0 + mz
        v[r] = max(s02 - mk, 0.0)
