"""The height grid (4.11) and its Kalman update (4.15), vectorised over chunks of measurements.

Every grid point (i, j) holds h_ij ~ N(mu_ij, sigma_ij^2).  A measurement z (height) with
variance Sigma_(z) (4.10) updates every grid point within the cut-off radius gamma l of it, with
the variance inflated by distance s: R = Sigma_(z) + sigma_t^2 (e^(s/l) - 1) (Sec. 4.4, "Update").
The neighbours come from k-d trees over the grid and the chunk (:class:`scipy.spatial.cKDTree`).

The thesis writes (4.15) with sigma_k = (1 - K) sigma_(k-1); the Kalman filter's variance update
is sigma_k^2 = (1 - K) sigma_(k-1)^2, used here.  A chunk of measurements is fused at once in
information form, precision += sum 1/R and mu = (mu/sigma^2 + sum z/R) / precision per point:
for a static height this equals the sequential scalar Kalman updates exactly, in any order.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from ddtp.bounds import bounded

if TYPE_CHECKING:
    from ddtp.drone.gp import SparseGP

FloatArray = NDArray[np.float64]


class HeightGrid:
    """(4.11) on the grid x (M,), y (N,): mean and variance per point, and the update (4.15)."""

    def __init__(
        self,
        x_m: FloatArray,
        y_m: FloatArray,
        mu0_m: float,
        sigma0_m: float,
        lengthscale_m: float,
        sigma_t: float,
        cutoff: float = 2.0,
    ) -> None:
        self.x_m, self.y_m = np.asarray(x_m, dtype=float), np.asarray(y_m, dtype=float)
        xx, yy = np.meshgrid(self.x_m, self.y_m)
        self.points = np.column_stack([xx.ravel(), yy.ravel()])
        self.tree = cKDTree(self.points)
        n = len(self.points)
        self.mu = np.full(n, float(mu0_m))
        self.var = np.full(n, float(sigma0_m) ** 2)
        self.l, self.sigma_t, self.radius = float(lengthscale_m), float(sigma_t), float(cutoff) * float(lengthscale_m)
        self.fused = 0

    @property
    def shape(self) -> tuple[int, int]:
        return (len(self.y_m), len(self.x_m))

    def mean_grid(self) -> FloatArray:
        return self.mu.reshape(self.shape)

    def std_grid(self) -> FloatArray:
        return np.sqrt(self.var).reshape(self.shape)

    def _pairs(self, pts: FloatArray, height_var_m2: FloatArray) -> tuple[np.ndarray, np.ndarray, FloatArray]:
        """(grid point, measurement, R) for every grid point within gamma l of a measurement.

        The pairs and their distances come at once from a k-d tree over the chunk against the grid's
        (:meth:`scipy.spatial.cKDTree.sparse_distance_matrix`, 3.4x faster than a ball query per point)."""
        pairs = cKDTree(pts[:, :2]).sparse_distance_matrix(self.tree, self.radius, output_type="ndarray")
        meas, cells, s = pairs["i"].astype(np.int64), pairs["j"].astype(np.int64), pairs["v"]
        r = np.asarray(height_var_m2, dtype=float)[meas] + self.sigma_t**2 * np.expm1(s / self.l)
        return cells, meas, r

    def information(self, points_m: FloatArray, height_var_m2: FloatArray) -> FloatArray:
        """The precision sum 1/R these measurements would add at every grid point (the map is unchanged)."""
        pts = np.asarray(points_m, dtype=float)
        cells, _, r = self._pairs(pts, height_var_m2)
        return np.bincount(cells, weights=1.0 / r, minlength=len(self.mu))

    def update(self, points_m: FloatArray, height_var_m2: FloatArray) -> int:
        """Fuse measurements (n, 3) with their height variances (n,); returns the (point, measurement) pairs used."""
        pts = np.asarray(points_m, dtype=float)
        if len(pts) == 0:
            return 0
        cells, meas, r = self._pairs(pts, height_var_m2)
        if len(cells) == 0:
            return 0
        n = len(self.mu)
        info = np.bincount(cells, weights=1.0 / r, minlength=n)
        info_z = np.bincount(cells, weights=pts[meas, 2] / r, minlength=n)
        prec = 1.0 / self.var + info
        self.mu = (self.mu / self.var + info_z) / prec
        self.var = 1.0 / prec
        self.fused += len(pts)
        return int(len(cells))

    @property
    def area_m2(self) -> float:
        return float((self.x_m[1] - self.x_m[0]) * (self.y_m[1] - self.y_m[0]))

    @classmethod
    def over(cls, extent_m: tuple[float, float, float, float], spacing_m: float, **kw: float) -> HeightGrid:
        """A grid of cell centres partitioning D = [x-, x+] x [y-, y+] into cells of about ``spacing_m``:
        A sum over the cells is the midpoint rule of (4.14b) over D."""
        x0, x1, y0, y1 = extent_m
        nx, ny = max(int(round((x1 - x0) / spacing_m)), 1), max(int(round((y1 - y0) / spacing_m)), 1)
        ex, ey = np.linspace(x0, x1, nx + 1), np.linspace(y0, y1, ny + 1)
        return cls(0.5 * (ex[1:] + ex[:-1]), 0.5 * (ey[1:] + ey[:-1]), **kw)

    def volume(self) -> tuple[float, float]:
        """Grid-only volume: A sum mu and A^2 sum sigma^2 (the form of (4.14b, c), without the GP)."""
        area = (self.x_m[1] - self.x_m[0]) * (self.y_m[1] - self.y_m[0])
        return float(area * self.mu.sum()), float(np.sqrt(area**2 * self.var.sum()))


@dataclass
class MapSettings:
    """The surface map: the height grid's spacing and the prior and kernel of (4.11)-(4.13) that
    the grid and the GP share; the schema of ``drone.map``."""

    spacing_m: float = bounded(0.5, gt=0.0)
    prior_mean_m: float = 0.3  # h_0: the nominal height, also the planners' flat surface
    prior_sigma_m: float = bounded(1.0, gt=0.0)
    lengthscale_m: float = bounded(1.0, gt=0.0)
    nu: float = bounded(1.5, choices=(0.5, 1.5, 2.5))  # the Matern kernel's smoothness
    cutoff: float = bounded(2.0, gt=0.0)  # gamma: the kernel is zero beyond gamma l

    def grid(self, extent_m: tuple[float, float, float, float], sigma_t: float) -> HeightGrid:
        """The height grid (4.11) over ``extent_m`` with the height noise ``sigma_t`` of one return."""
        return HeightGrid.over(
            extent_m,
            self.spacing_m,
            mu0_m=self.prior_mean_m,
            sigma0_m=self.prior_sigma_m,
            lengthscale_m=self.lengthscale_m,
            sigma_t=sigma_t,
            cutoff=self.cutoff,
        )

    def gp(self, grid: HeightGrid) -> SparseGP:
        """The GP (4.12)-(4.14) over the grid's points."""
        from ddtp.drone.gp import SparseGP  # scikit-learn's kernels: imported where a GP is built

        return SparseGP(
            grid.points, grid.area_m2, self.lengthscale_m, self.nu, self.cutoff, self.prior_mean_m, self.prior_sigma_m
        )
