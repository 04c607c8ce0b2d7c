"""The height grid (4.11) and its Kalman update (4.15), vectorised over chunks of measurements.

Every grid point (i, j) holds h_ij ~ N(mu_ij, sigma_ij^2).  A measurement z (height) with
variance Sigma_(z) (4.10) updates every grid point within the cut-off radius gamma l of it, with
the variance inflated by distance s: R = Sigma_(z) + sigma_t^2 (e^(s/l) - 1) (Sec. 4.4, "Update").
The grid is regular, so the points within gamma l of a measurement are a window of rows and columns
around it: one compiled pass (numba) over the measurements sums each one's 1/R and z/R into the
points of its window within gamma l, without forming the (point, measurement) pairs.

The thesis writes (4.15) with sigma_k = (1 - K) sigma_(k-1); the Kalman filter's variance update
is sigma_k^2 = (1 - K) sigma_(k-1)^2, used here.  A chunk of measurements is fused at once in
information form, precision += sum 1/R and mu = (mu/sigma^2 + sum z/R) / precision per point:
for a static height this equals the sequential scalar Kalman updates exactly, in any order.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numba
import numpy as np
from numpy.typing import NDArray

from ddtp.bounds import bounded
from ddtp.errors import ArgumentError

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
        n = len(self.points)
        self.mu = np.full(n, float(mu0_m))
        self.var = np.full(n, float(sigma0_m) ** 2)
        self.l, self.sigma_t, self.radius = float(lengthscale_m), float(sigma_t), float(cutoff) * float(lengthscale_m)
        self.fused = 0
        steps = [np.diff(a) for a in (self.x_m, self.y_m)]
        if any(len(d) == 0 or np.any(d <= 0) or np.ptp(d) > 1e-9 * d[0] for d in steps):
            raise ArgumentError("x_m, y_m", "the height grid needs >= 2 points per axis, evenly spaced and increasing")

    @property
    def shape(self) -> tuple[int, int]:
        return (len(self.y_m), len(self.x_m))

    def mean_grid(self) -> FloatArray:
        return self.mu.reshape(self.shape)

    def std_grid(self) -> FloatArray:
        return np.sqrt(self.var).reshape(self.shape)

    def information(self, points_m: FloatArray, height_var_m2: FloatArray) -> FloatArray:
        """The precision sum 1/R these measurements would add at every grid point (the map is unchanged)."""
        pts = np.ascontiguousarray(points_m, dtype=float)
        info = np.zeros(len(self.mu))
        if len(pts):
            self._accumulate(pts, height_var_m2, _INFO, info, np.zeros(0))
        return info

    def update(self, points_m: FloatArray, height_var_m2: FloatArray) -> int:
        """Fuse measurements (n, 3) with their height variances (n,); returns the (point, measurement) pairs used."""
        pts = np.ascontiguousarray(points_m, dtype=float)
        if len(pts) == 0:
            return 0
        n = len(self.mu)
        info, info_z = np.zeros(n), np.zeros(n)
        pairs = self._accumulate(pts, height_var_m2, _INFO_Z, info, info_z)
        if pairs == 0:
            return 0
        prec = 1.0 / self.var + info
        self.mu = (self.mu / self.var + info_z) / prec
        self.var = 1.0 / prec
        self.fused += len(pts)
        return pairs

    def _accumulate(self, pts: FloatArray, height_var_m2: FloatArray, mode: int, a: FloatArray, b: FloatArray) -> int:
        hv = np.ascontiguousarray(height_var_m2, dtype=float)
        return int(_accumulate(pts, hv, self.x_m, self.y_m, self.radius, self.l, self.sigma_t**2, mode, a, b))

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


_INFO, _INFO_Z = 0, 1  # what _accumulate sums


@numba.njit(cache=True)
def _accumulate(pts, height_var, x_m, y_m, radius, l, sigma_t2, mode, a, b):  # pragma: no cover - compiled
    """For every measurement k and grid point c = (x_j, y_i) within ``radius`` of it (distance s),
    R = Sigma_(z),k + sigma_t^2 (e^(s/l) - 1): a[c] += 1/R and, with ``mode`` _INFO_Z, b[c] += z_k/R.
    The even spacing bounds the window searched (one point wider each way).  Returns the number of pairs."""
    nx, ny = x_m.shape[0], y_m.shape[0]
    x0, y0 = x_m[0], y_m[0]
    dx, dy = (x_m[-1] - x0) / (nx - 1), (y_m[-1] - y0) / (ny - 1)
    r2_outer = radius * radius * (1.0 + 1e-9)
    pairs = 0
    for k in range(pts.shape[0]):
        x, y = pts[k, 0], pts[k, 1]
        j0 = max(int(np.floor((x - radius - x0) / dx)), 0)
        j1 = min(int(np.ceil((x + radius - x0) / dx)), nx - 1)
        i0 = max(int(np.floor((y - radius - y0) / dy)), 0)
        i1 = min(int(np.ceil((y + radius - y0) / dy)), ny - 1)
        for i in range(i0, i1 + 1):
            ddy = y_m[i] - y
            for j in range(j0, j1 + 1):
                ddx = x_m[j] - x
                d2 = ddx * ddx + ddy * ddy
                if d2 > r2_outer:  # clearly outside: no square root
                    continue
                s = np.sqrt(d2)
                if s <= radius:
                    r = height_var[k] + sigma_t2 * (np.exp(s / l) - 1.0)  # exp, not expm1: about 2x faster in numba; at
                    # s/l near 0, where expm1 is exact and exp - 1 is not, adds < 1e-16 sigma_t^2 to R
                    c = i * nx + j
                    a[c] += 1.0 / r
                    if mode == _INFO_Z:
                        b[c] += pts[k, 2] / r
                    pairs += 1
    return pairs
