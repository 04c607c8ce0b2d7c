"""A calibrated volume estimate: a plane through each cell's own returns, a GP with hyperparameters
from them for the cells without any, and the error the pose shares across returns (beyond the thesis;
its (4.13)-(4.15) stay the ``thesis`` estimator of :mod:`ddtp.drone.fusion` and :mod:`ddtp.drone.gp`).

Why (4.14c) is overconfident: (4.15) fuses every return into every grid point within gamma l as an
independent measurement, so sigma^V shrinks as 1/sqrt(returns), while (i) the kernel-weighted mean of
the returns near a spot is biased where they are uneven (denser on the higher, sensor-facing parts,
none behind ridges, one-sided at the domain's edge); (ii) all returns of one moment share the drone's
pose error, which its filter correlates over seconds.  This estimator treats each:

1. **Cells.**  Cell c (the height grid's cells, area A, centre x_c) holds the n_c returns that fall
   in it.  Its mean height is the intercept of the plane z = b0 + b1 u + b2 v (u, v: offsets from
   x_c) fitted to them by least squares with the slopes' prior N(0, sigma_t^2) (:meth:`ReturnBins.
   cell_heights`): for a plane, b0 is its mean over the cell wherever in the cell the returns lie.
   y_c = b0, r_c = sigma_e^2 [(X'X + Lambda)^-1]_00, sigma_e^2 the larger of the returns' mean
   Sigma_(z) (4.10) and the fit's residual mean square.
2. **Unseen cells.**  y_c = f(x_c) + e_c, f ~ GP(m, sum_i sigma_i^2 k_(l_i)) with two Matern (4.12)
   components (the terrain's detail, l_1, and its relief, l_2), e_c ~ N(0, r_c + tau^2): sigma_i, l_i
   and the nugget tau maximise the marginal likelihood of a subsample of the cells
   (:class:`sklearn.gaussian_process.GaussianProcessRegressor`), m = mean y.  The unseen cells U are
   predicted from the seen cells N near them (all within ``reach`` l_1, a thinned set within
   ``reach`` l_1 + l_2): f_U = m + K_UN alpha, alpha = (K_NN + D)^-1 (y_N - m), and
   Var(sum_U f) = 1'K_UU 1 - w'K_NU 1, w = (K_NN + D)^-1 K_NU 1.
   mu^V = A (sum_seen y_c + sum_U f_c); (sigma_cells^V)^2 = A^2 (sum_seen r_c + Var(sum_U f)).
2b. **Shadows.**  A cell without returns that a ray passed over (on its way to a return elsewhere) lies
   below it: its ceiling u_c is the lowest such ray height over it (:meth:`ReturnBins.add`, from the
   estimated sensor positions).  Each such cell's GP marginal N(mu_c, s_c^2) is multiplied by the soft
   bound Phi((u_c - f_c) / sigma_r) and replaced by that product's moments (:func:`_shadow_bounds`;
   sigma_r from :func:`ceiling_variance`); the covariances keep their correlations, scaled by
   d_c = s_c' / s_c: Var(sum_U f) = d'K_UU d - (K_NU d)'(K_NN + D)^-1 (K_NU d).  An approximation
   (each bound on its own marginal, one pass), exact for a single cell.  Cells no ray passed over (the
   domain's edges beyond the swaths) keep the GP's prediction.
3. **The pose's share.**  A return's height moves with the estimation error x_s of the pose of its
   control step s as dz_k = dp_z + (dz/d(psi, theta, phi)) da (4.9); mu^V moves with it as
   a_k = A (1 + w_c + (|U| - 1'w) / |seen|) / n_c (its cell's own term, the unseen cells' through
   w and m), so V errs by u = sum_s beta_s' x_s, beta_s = sum_{k in s} a_k (0, 0, 1, 0, 0, 0, dz_k/da).
   The error state x = (position, velocity, attitude error) evolves as the twin's filters make it
   evolve, x_(s+1) = Phi_s x_s + n_s: prediction F, Q (:func:`ddtp.drone.flight.filter_model`) and at
   a vision fix (I - K H) and the fix's Sigma^chi through the gains, all logged in the
   :class:`~ddtp.drone.flight.Track`.  Backwards, lambda_S = beta_S, lambda_s = beta_s + Phi_s' lambda_(s+1),
   and Var u = lambda_0' P_0 lambda_0 + sum_s lambda_(s+1)' N_s lambda_(s+1) (:func:`pose_error_variance`):
   exact for the linear filter, O(steps).  (sigma^V)^2 = (sigma_cells^V)^2 + Var u.  Horizontal pose
   errors move the points sideways; over slopes of either sign their effect on V averages out, and
   they are left out.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray

from ddtp.bounds import bounded
from ddtp.drone.flight import FlightSettings, Track, filter_model
from ddtp.errors import ArgumentError

FloatArray = NDArray[np.float64]


@dataclass
class VolumeSettings:
    """The calibrated estimator's settings; the schema of ``drone.volume``."""

    fit_cells: int = bounded(400, ge=20)  # observed cells the hyperparameter fit subsamples
    fit_seed: int = 0  # which subsample
    short_lengthscale_m: tuple[float, float] = bounded((0.1, 2.0), increasing=True)  # the detail's l range
    long_lengthscale_m: tuple[float, float] = bounded((2.0, 8.0), increasing=True)  # the relief's l range
    reach: float = bounded(
        2.0, gt=0.0
    )  # unseen cells are conditioned on the seen ones within reach l_1 (+ l_2, thinned)
    max_conditioning: int = bounded(1200, ge=10)  # at most this many of them (the wide ones thinned evenly)
    shadows: bool = True  # bound the unseen cells under the rays that passed over them (step 2b)


class ReturnBins:
    """The returns of a flight, binned into the height grid's cells as they arrive: per cell the sums
    a least-squares plane through its returns needs; per return its point, Sigma_(z), control step and
    dz/da (for the pose's share)."""

    # per-cell sums: n, u, v, uu, uv, vv, z, zu, zv, zz, Sigma_(z)  (u, v: offsets from the cell's centre)
    _SUMS = 11

    def __init__(self, x_m: FloatArray, y_m: FloatArray) -> None:
        self.x_m, self.y_m = np.asarray(x_m, dtype=float), np.asarray(y_m, dtype=float)
        self.dx, self.dy = float(self.x_m[1] - self.x_m[0]), float(self.y_m[1] - self.y_m[0])
        self.sums = np.zeros((len(self.x_m) * len(self.y_m), self._SUMS))
        self._points: list[FloatArray] = []
        self._var: list[FloatArray] = []
        self._steps: list[NDArray[np.intp]] = []
        self._dz_datt: list[FloatArray] = []
        self.ceiling = np.full(len(self.sums), np.inf)  # the lowest ray above each cell (its shadow's bound)

    @property
    def count(self) -> FloatArray:
        return self.sums[:, 0]

    def cell_of(self, xy: FloatArray) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        """(row, column) of the cell each point falls in (points beyond the edge cells count in them)."""
        j = np.clip(np.floor((xy[:, 0] - self.x_m[0]) / self.dx + 0.5).astype(np.intp), 0, len(self.x_m) - 1)
        i = np.clip(np.floor((xy[:, 1] - self.y_m[0]) / self.dy + 0.5).astype(np.intp), 0, len(self.y_m) - 1)
        return i, j

    def add(
        self,
        points_m: FloatArray,
        height_var_m2: FloatArray,
        steps: NDArray[np.intp],
        dz_datt: FloatArray,
        origins_m: FloatArray | None = None,
    ) -> None:
        """Bin returns; with ``origins_m`` (the estimated sensor position of each, (n, 3)) also lower each
        cell's ceiling to the lowest height at which a ray passed over it on its way to a return elsewhere."""
        p = np.asarray(points_m, dtype=float)
        if origins_m is not None and len(p):
            _carve(
                np.ascontiguousarray(origins_m, dtype=float),
                np.ascontiguousarray(p),
                float(self.x_m[0]),
                float(self.y_m[0]),
                self.dx,
                self.dy,
                len(self.x_m),
                len(self.y_m),
                self.ceiling,
            )
        i, j = self.cell_of(p)
        c = i * len(self.x_m) + j
        u, v, z = p[:, 0] - self.x_m[j], p[:, 1] - self.y_m[i], p[:, 2]
        terms = (np.ones_like(u), u, v, u * u, u * v, v * v, z, z * u, z * v, z * z, height_var_m2)
        for k, t in enumerate(terms):
            self.sums[:, k] += np.bincount(c, weights=t, minlength=len(self.sums))
        self._points.append(p)
        self._var.append(np.asarray(height_var_m2, dtype=float))
        self._steps.append(np.asarray(steps, dtype=np.intp))
        self._dz_datt.append(np.asarray(dz_datt, dtype=float))

    def cell_heights(self, slope_sigma: float) -> tuple[NDArray[np.intp], FloatArray, FloatArray]:
        """(cells with returns, their height y_c, its variance r_c): the plane z = b0 + b1 u + b2 v through
        each cell's returns, its mean over the cell b0 (the plane's value at the centre), with the slopes'
        prior N(0, slope_sigma^2) (well posed for one return or one scan line); the returns' variance
        sigma_e^2 = max(mean Sigma_(z), residual mean square), r_c = sigma_e^2 [(X'X + Lambda)^-1]_00."""
        seen = np.nonzero(self.count > 0)[0]
        n, su, sv, suu, suv, svv, sz, szu, szv, szz, svar = self.sums[seen].T
        xtx = np.stack([np.stack([n, su, sv], -1), np.stack([su, suu, suv], -1), np.stack([sv, suv, svv], -1)], axis=-2)
        xtz = np.stack([sz, szu, szv], -1)
        noise = svar / n
        beta = np.zeros((len(seen), 3))
        for _ in range(2):  # the ridge from the noise, the noise from the fit's residuals
            reg = xtx.copy()
            reg[:, 1, 1] += noise / slope_sigma**2
            reg[:, 2, 2] += noise / slope_sigma**2
            beta = np.linalg.solve(reg, xtz[..., None])[..., 0]
            rss = szz - 2 * np.einsum("nk,nk->n", beta, xtz) + np.einsum("nk,nkl,nl->n", beta, xtx, beta)
            noise = np.maximum(svar / n, np.where(n > 3, np.clip(rss, 0.0, None) / np.maximum(n - 3, 1), 0.0))
        reg = xtx.copy()
        reg[:, 1, 1] += noise / slope_sigma**2
        reg[:, 2, 2] += noise / slope_sigma**2
        r = noise * np.linalg.inv(reg)[:, 0, 0]
        return seen, beta[:, 0], r

    def returns(self) -> tuple[FloatArray, FloatArray, NDArray[np.intp], FloatArray]:
        """Every return's point (n, 3), Sigma_(z), control step and dz/da, in the order they came."""
        if not self._points:
            return np.zeros((0, 3)), np.zeros(0), np.zeros(0, np.intp), np.zeros((0, 3))
        return tuple(np.concatenate(v) for v in (self._points, self._var, self._steps, self._dz_datt))  # type: ignore[return-value]


@numba.njit(cache=True, nogil=True)
def _carve(origins, points, x0, y0, dx, dy, nx, ny, ceiling):  # pragma: no cover - compiled
    """ceiling[c] = min(ceiling[c], z of each ray o -> p sampled every half cell over cell c), the ray's
    own end cell left out (its return bins there)."""
    h = 0.5 * min(dx, dy)
    for k in range(len(points)):
        ox, oy, oz = origins[k, 0], origins[k, 1], origins[k, 2]
        ex, ey, ez = points[k, 0] - ox, points[k, 1] - oy, points[k, 2] - oz
        n = int(np.sqrt(ex * ex + ey * ey) / h)
        je = int(np.floor((points[k, 0] - x0) / dx + 0.5))
        ie = int(np.floor((points[k, 1] - y0) / dy + 0.5))
        for s in range(n):
            t = s / n
            j = int(np.floor((ox + t * ex - x0) / dx + 0.5))
            i = int(np.floor((oy + t * ey - y0) / dy + 0.5))
            if i < 0 or j < 0 or i >= ny or j >= nx or (i == ie and j == je):
                continue
            z = oz + t * ez
            c = i * nx + j
            if z < ceiling[c]:
                ceiling[c] = z


@dataclass
class VolumeEstimate:
    volume_m3: float  # mu^V
    volume_sd_m3: float  # sigma^V = sqrt(sigma_GP^2 + Var u)
    gp_sd_m3: float  # sigma_GP^V: the cells' own errors and the unseen ones
    pose_sd_m3: float  # sqrt(Var u): the error the pose shares across returns
    sigma_f_m: float  # the short component's sigma and l
    lengthscale_m: float
    sigma_long_m: float  # the long component's
    lengthscale_long_m: float
    nugget_m: float  # tau
    cells_observed: int
    mean_m: FloatArray  # the posterior mean per cell
    seen: NDArray[np.intp]  # the cells with returns (the others: the GP's prediction)
    unseen_sd_m3: float  # A sqrt(Var(sum_U f)): sigma_GP^V's share from the unseen cells


def fit_hyperparameters(
    xy: FloatArray, y: FloatArray, r: FloatArray, nu: float, settings: VolumeSettings
) -> tuple[list[tuple[float, float]], float]:
    """([(sigma_1, l_1), (sigma_2, l_2)], tau) maximising the marginal likelihood of a subsample of
    the observed cells' heights y about their mean: a short and a long Matern component (the
    terrain's detail and its relief), observation variances r plus the nugget tau^2."""
    from sklearn.exceptions import ConvergenceWarning
    from sklearn.gaussian_process import GaussianProcessRegressor
    from sklearn.gaussian_process.kernels import ConstantKernel, Matern, WhiteKernel

    rng = np.random.default_rng(settings.fit_seed)
    take = rng.choice(len(y), size=min(settings.fit_cells, len(y)), replace=False)
    spread = max(float(np.var(y)), 1e-6)

    def component(bounds: tuple[float, float]) -> Any:
        lo, hi = bounds
        return ConstantKernel(spread / 2, (1e-8, 1e4)) * Matern(float(np.sqrt(lo * hi)), (lo, hi), nu=nu)

    kernel = (
        component(settings.short_lengthscale_m)
        + component(settings.long_lengthscale_m)
        + WhiteKernel(1e-4, (1e-10, 1e1))
    )
    gpr = GaussianProcessRegressor(kernel, alpha=r[take], normalize_y=False, random_state=settings.fit_seed)
    with warnings.catch_warnings():  # a component the data do not need ends at a bound: a result, not a fault
        warnings.simplefilter("ignore", ConvergenceWarning)
        gpr.fit(xy[take], y[take] - y.mean())
    k = gpr.kernel_
    parts = [(float(np.sqrt(c.k1.constant_value)), float(c.k2.length_scale)) for c in (k.k1.k1, k.k1.k2)]
    return parts, float(np.sqrt(k.k2.noise_level))


def calibrated_volume(
    bins: ReturnBins,
    track: Track,
    flight: FlightSettings,
    nu: float,
    slope_sigma: float,
    settings: VolumeSettings,
) -> VolumeEstimate:
    """The module docstring's estimate from a flight's binned returns and its logged filters."""
    import scipy.linalg  # here: ddtp.config imports this module for its settings, every stage at start
    from scipy.spatial import cKDTree

    seen, y, r = bins.cell_heights(slope_sigma)
    if len(seen) < 3:
        raise ArgumentError("bins", f"{len(seen)} cells hold returns: too few to fit the surface's GP")
    xx, yy = np.meshgrid(bins.x_m, bins.y_m)
    pts = np.column_stack([xx.ravel(), yy.ravel()])
    n = len(pts)
    parts, tau = fit_hyperparameters(pts[seen], y, r, nu, settings)
    m = float(y.mean())
    area = bins.dx * bins.dy
    mean = np.full(n, m)
    mean[seen] = y
    unseen = np.setdiff1d(np.arange(n), seen)
    w_near = np.zeros(len(seen))  # d (sum of the unseen cells' means) / d y over the seen cells
    unseen_var = 0.0
    global_share = len(unseen) / len(seen)  # each seen cell's share of m in the unseen cells: (|U| - 1'w) / |X|
    if len(unseen):
        # the unseen cells from the seen ones near them: all within reach l_1 (the detail), and a thinned
        # set within l_1 reach + l_2 (the relief), at most max_conditioning in all
        dist = cKDTree(pts[unseen]).query(pts[seen])[0]
        local = np.nonzero(dist <= settings.reach * parts[0][1])[0]
        wide = np.nonzero((dist > settings.reach * parts[0][1]) & (dist <= settings.reach * parts[0][1] + parts[1][1]))[
            0
        ]
        room = max(settings.max_conditioning - len(local), 0)
        if len(local) > settings.max_conditioning:
            local = local[:: int(np.ceil(len(local) / settings.max_conditioning))]
        if len(wide) > room:
            wide = wide[:: int(np.ceil(len(wide) / room))] if room else wide[:0]
        near = np.concatenate([local, wide])
        k_nn = _covariance(pts[seen[near]], pts[seen[near]], parts, nu) + np.diag(r[near] + tau**2)
        starts = range(0, len(unseen), _BLOCK)  # U's kernels in blocks of bounded memory
        chol = scipy.linalg.cho_factor(k_nn, lower=True)
        alpha = scipy.linalg.cho_solve(chol, y[near] - m)
        k0 = sum(sf**2 for sf, _ in parts)
        post_var = np.empty(len(unseen))
        k_nu1 = np.zeros(len(near))
        for a in starts:
            k_nb = _covariance(pts[seen[near]], pts[unseen[a : a + _BLOCK]], parts, nu)
            mean[unseen[a : a + _BLOCK]] = m + k_nb.T @ alpha
            post_var[a : a + _BLOCK] = k0 - np.einsum("nb,nb->b", k_nb, scipy.linalg.cho_solve(chol, k_nb))
            k_nu1 += k_nb.sum(axis=1)
        w = scipy.linalg.cho_solve(chol, k_nu1)
        global_share = (len(unseen) - float(w.sum())) / len(seen)
        d = np.ones(len(unseen))  # each unseen cell's sd after its shadow's bound over before
        if settings.shadows:
            _, ret_var, _, _ = bins.returns()
            d = _shadow_bounds(
                mean, unseen, post_var, bins.ceiling[unseen], ceiling_variance(bins, slope_sigma, ret_var)
            )
        k_nud = np.zeros(len(near))
        k_uu = 0.0
        for a in starts:
            b, db = unseen[a : a + _BLOCK], d[a : a + _BLOCK]
            k_nud += _covariance(pts[seen[near]], pts[b], parts, nu) @ db
            k_uu += sum(
                float(db @ _covariance(pts[b], pts[unseen[c : c + _BLOCK]], parts, nu) @ d[c : c + _BLOCK])
                for c in starts
            )
        unseen_var = k_uu - float(k_nud @ scipy.linalg.cho_solve(chol, k_nud))
        if unseen_var < 0:
            raise ArithmeticError(
                f"d' Sigma_UU d = {unseen_var:.3g} < 0: the GP's covariance is not positive semidefinite"
            )
        w_near[near] = w
    gp_var = area**2 * (float(np.sum(r)) + unseen_var)
    # the pose's share: a_k = d mu^V / dz_k = A (1 + w_c + (|U| - 1'w) / |X|) / n_c for the cell c of return k
    pts_k, _, steps, dz_datt = bins.returns()
    i, j = bins.cell_of(pts_k)
    weight = np.zeros(n)
    weight[seen] = area * (1.0 + w_near + global_share) / bins.count[seen]
    a_k = weight[i * len(bins.x_m) + j]
    beta = np.zeros((len(track.t_s), 9))
    np.add.at(beta[:, 2], steps, a_k)
    for c in range(3):
        np.add.at(beta[:, 6 + c], steps, a_k * dz_datt[:, c])
    pose_var = pose_error_variance(track, beta, flight)
    return VolumeEstimate(
        volume_m3=float(area * mean.sum()),
        volume_sd_m3=float(np.sqrt(gp_var + pose_var)),
        gp_sd_m3=float(np.sqrt(gp_var)),
        pose_sd_m3=float(np.sqrt(pose_var)),
        sigma_f_m=parts[0][0],
        lengthscale_m=parts[0][1],
        sigma_long_m=parts[1][0],
        lengthscale_long_m=parts[1][1],
        nugget_m=tau,
        cells_observed=int(len(seen)),
        mean_m=mean,
        seen=seen,
        unseen_sd_m3=float(area * np.sqrt(unseen_var)),
    )


_BLOCK = 2000  # a dense kernel block is at most 2000 x 2000 doubles (32 MB)


def ceiling_variance(bins: ReturnBins, slope_sigma: float, return_var: FloatArray) -> float:
    """The softness sigma_r^2 of a shadow's bound on a cell's mean height: the ray passes over one spot of
    the cell, whose mean differs from the terrain there by the slope times the offset (sigma_t^2 (dx^2 +
    dy^2) / 12 for an offset uniform over the cell), and the ray's own height errs as a return's does
    (the median Sigma_(z) (4.10))."""
    spot = slope_sigma**2 * (bins.dx**2 + bins.dy**2) / 12.0
    return float(spot + (np.median(return_var) if len(return_var) else 0.0))


def _shadow_bounds(
    mean: FloatArray, unseen: NDArray[np.intp], post_var: FloatArray, ceiling: FloatArray, ceiling_var: float
) -> FloatArray:
    """The module docstring's step 2b, in place on ``mean``: each unseen cell under a ray (finite ceiling u)
    gets the moments of its GP marginal N(mu, s^2) times the soft bound Phi((u - f) / sigma_r):
    z = (u - mu) / sqrt(v), v = s^2 + sigma_r^2, lambda = phi(z) / Phi(z),
    mu' = mu - s^2 lambda / sqrt(v), s'^2 = s^2 - s^4 lambda (lambda + z) / v.  Returns s' / s per cell."""
    from scipy.special import log_ndtr
    from scipy.stats import norm

    d = np.ones(len(unseen))
    under = np.isfinite(ceiling)
    if not under.any():
        return d
    s2 = np.maximum(post_var[under], 1e-12)
    v = s2 + ceiling_var
    z = (ceiling[under] - mean[unseen[under]]) / np.sqrt(v)
    lam = np.exp(norm.logpdf(z) - log_ndtr(z))
    mean[unseen[under]] -= s2 * lam / np.sqrt(v)
    d[under] = np.sqrt(np.clip(1.0 - s2 * lam * (lam + z) / v, 0.0, 1.0))
    return d


def _covariance(a: FloatArray, b: FloatArray, parts: list[tuple[float, float]], nu: float) -> FloatArray:
    """sum over the components of sigma^2 k_l(|a_i - b_j|) (4.12), dense."""
    from scipy.spatial.distance import cdist
    from sklearn.gaussian_process.kernels import Matern

    d = cdist(a, b)
    out = np.zeros_like(d)
    for sigma, ell in parts:
        out += sigma**2 * Matern(length_scale=ell, nu=nu)(d.reshape(-1, 1), np.zeros((1, 1)))[:, 0].reshape(d.shape)
    return out


def pose_error_variance(track: Track, beta: FloatArray, flight: FlightSettings) -> float:
    """Var(sum_s beta_s' x_s) for the error state x_s = (position, velocity, attitude error) after
    control step s of ``track`` (the module docstring's backward recursion)."""
    F, _, Q, q_att = filter_model(flight)
    if len(beta) != len(track.t_s):
        raise ArgumentError("beta", f"one row per control step: {len(beta)} rows for {len(track.t_s)} steps")
    return float(
        _pose_error_variance(
            np.ascontiguousarray(beta, dtype=float), track.filter_p, track.sigma_x, track.fix_gain, track.att_gain,
            track.fix_sigma, F, Q, q_att,
        )
    )  # fmt: skip


@numba.njit(cache=True)
def _pose_error_variance(beta, filter_p, sigma_x, fix_gain, att_gain, fix_sigma, F, Q, q_att):  # pragma: no cover
    steps = beta.shape[0]
    lam = beta[steps - 1].copy()
    var = 0.0
    phi, g = np.zeros((9, 9)), np.zeros((9, 6))
    h = np.zeros((3, 6))
    h[0, 0] = h[1, 1] = h[2, 2] = 1.0
    for s in range(steps - 2, -1, -1):
        # the transition from step s to s + 1: prediction, then the fix of step s + 1 (if any)
        k = fix_gain[s + 1]
        ikh = np.eye(6) - k @ h
        phi[:] = 0.0
        phi[:6, :6] = ikh @ F
        noise = np.zeros((9, 9))
        noise[:6, :6] = ikh @ Q @ ikh.T
        for i in range(3):
            ga = att_gain[s + 1, i]
            phi[6 + i, 6 + i] = 1.0 - ga
            noise[6 + i, 6 + i] = (1.0 - ga) ** 2 * q_att
        g[:] = 0.0
        g[:6, :3] = k
        for i in range(3):
            g[6 + i, 3 + i] = att_gain[s + 1, i]
        noise += g @ fix_sigma[s + 1] @ g.T
        var += lam @ noise @ lam
        lam = beta[s] + phi.T @ lam
    p0 = np.zeros((9, 9))
    p0[:6, :6] = filter_p[0]
    for i in range(3):
        p0[6 + i, 6 + i] = sigma_x[0, 3 + i, 3 + i]
    return var + lam @ p0 @ lam
