"""The rotating 2D LiDAR (Sec. 4.4, (4.8)-(4.10)): ray casting against the terrain, hit points
from the *estimated* pose, and their covariance condensed to a height variance.

The scan plane is the drone's body y-z plane (across the flight direction); the beam at angle
alpha points along d(alpha) = (0, sin alpha, -cos alpha) in the body frame (alpha = 0: straight
down).  Rays are cast against the bilinear terrain by marching at ``step_m`` from d_min to d_max
and refining the first crossing by bisection, all rays of a chunk at once (numpy), each from its
own pose; the march runs only inside the slab min h <= z <= max h, where a crossing can be.  A ray
that meets the terrain behind a ridge stops there, so shadows arise by themselves.  Returns beyond the range
limits [d_min, d_max] are dropped.

- (4.8) z^m = p_hat + R(theta_hat) d_l d(alpha_meas): the hit point in the global frame;
- (4.9) Sigma^m = J_x Sigma^x J_x' + J_alpha sigma_alpha^2 J_alpha' + J_d sigma_d^2 J_d', with the
  Jacobians of (4.8) in the pose (position and attitude), the angle and the range;
- (4.10) Sigma_(z)^m = [sigma_t sigma_t 1] Sigma^m [sigma_t sigma_t 1]': horizontal errors become
  height errors through the terrain's slope statistics.  Implemented as written: its cross terms
  sigma_t Sigma_xz, sigma_t Sigma_yz make it differ between beams left and right of the drone
  (9.26e-4 against 8.83e-4 m^2 at alpha = +-0.7 in one check); the expectation over a zero-mean
  slope, sigma_t^2 (Sigma_xx + Sigma_yy) + Sigma_zz, would not.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ddtp.bounds import bounded
from ddtp.drone.localisation import rotations
from ddtp.drone.terrain import Terrain

FloatArray = NDArray[np.float64]


@dataclass
class Lidar:
    """Sensor parameters: rate, rotation, range limits, noise; the schema of ``drone.lidar``."""

    samples_per_s: float = bounded(10_000.0, gt=0.0)  # the thesis's ~10^4 samples/s
    revolutions_per_s: float = bounded(10.0, gt=0.0)
    d_min_m: float = bounded(0.5, ge=0.0)
    d_max_m: float = bounded(12.0, gt=0.0)
    range_sigma_m: float = bounded(0.02, ge=0.0)
    angle_sigma_rad: float = bounded(0.002, ge=0.0)
    step_m: float = bounded(0.1, gt=0.0)  # ray-march step of cast (the DEM's cells are 7-9 cm)

    def angles(self, t0_s: float, n: int) -> tuple[FloatArray, FloatArray]:
        """Sample times and beam angles of n consecutive samples from t0."""
        t = t0_s + np.arange(n) / self.samples_per_s
        return t, np.mod(2 * np.pi * self.revolutions_per_s * t, 2 * np.pi)


def beam_directions(alpha: FloatArray) -> FloatArray:
    """d(alpha) in the body frame, (n, 3)."""
    return np.column_stack([np.zeros_like(alpha), np.sin(alpha), -np.cos(alpha)])


def cast(
    terrain: Terrain,
    origin: FloatArray,
    directions_g: FloatArray,
    d_min: float,
    d_max: float,
    step: float,
    bisections: int = 8,
) -> FloatArray:
    """Range to the first terrain crossing along each ray (nan: no hit within [d_min, d_max]).

    ``origin`` is one point (3,) or one per ray (n, 3).  The march at ``step`` finds the first sample
    below the surface, bisection then refines the crossing; a ray that starts below the surface or
    leaves D before crossing has no return."""
    d = np.asarray(directions_g, dtype=float)
    n = len(d)
    o = np.broadcast_to(np.asarray(origin, dtype=float), (n, 3))
    h_lo, h_hi = float(terrain.heights_m.min()), float(terrain.heights_m.max())
    dz = d[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        t_hi = np.where(dz != 0, (h_hi - o[:, 2]) / dz, np.where(o[:, 2] <= h_hi, -np.inf, np.inf))  # where z = max h
        t_lo = np.where(dz != 0, (h_lo - o[:, 2]) / dz, np.where(o[:, 2] >= h_lo, -np.inf, np.inf))  # where z = min h
    t_enter = np.where(dz < 0, t_hi, np.where(dz > 0, t_lo, -np.inf))
    t_exit = np.where(dz < 0, t_lo, np.where(dz > 0, t_hi, np.inf))
    if np.any(dz == 0):
        flat = dz == 0
        inside_slab = (o[:, 2] >= h_lo) & (o[:, 2] <= h_hi)
        t_enter[flat] = np.where(inside_slab[flat], -np.inf, np.inf)
    t0 = np.maximum(d_min, t_enter - step)  # a step above the slab, so a ray entering it on a top is caught
    t1 = np.minimum(d_max, t_exit + step)  # past the slab by a step: rounding at z = min h must not lose the hit
    out = np.full(n, np.nan)
    active = np.nonzero(t0 <= t1)[0]
    lo = t0[active]
    ox, oy, oz = o[active, 0], o[active, 1], o[active, 2]
    dx_, dy_, dz_ = d[active, 0], d[active, 1], d[active, 2]
    x_min, x_max, y_min, y_max = terrain.extent_m

    def gap(idx: np.ndarray, t: np.ndarray) -> np.ndarray:
        x, y = ox[idx] + t * dx_[idx], oy[idx] + t * dy_[idx]
        g = oz[idx] + t * dz_[idx] - terrain.height_at(x, y)
        return np.where((x >= x_min) & (x <= x_max) & (y >= y_min) & (y <= y_max), g, np.inf)

    idx = np.arange(len(active))
    g0 = gap(idx, lo)
    alive = g0 > 0  # a ray that starts at or below the surface has no return
    idx, prev = idx[alive], lo[alive]
    end = t1[active]
    hit_idx, hit_lo, hit_hi = [], [], []
    while len(idx):
        t = np.minimum(prev + step, end[idx])
        g = gap(idx, t)
        crossed = g <= 0
        hit_idx.append(idx[crossed])
        hit_lo.append(prev[crossed])
        hit_hi.append(t[crossed])
        go_on = ~crossed & (t < end[idx])
        idx, prev = idx[go_on], t[go_on]
    if hit_idx:
        k = np.concatenate(hit_idx)
        a, b = np.concatenate(hit_lo), np.concatenate(hit_hi)
        for _ in range(bisections):  # the crossing lies in [a, b]: halve it (steep walls defeat a linear guess)
            mid = 0.5 * (a + b)
            above = gap(k, mid) > 0
            a, b = np.where(above, mid, a), np.where(above, b, mid)
        out[active[k]] = 0.5 * (a + b)
    return out


def _poses(chi: FloatArray, n: int) -> FloatArray:
    c = np.asarray(chi, dtype=float)
    return np.broadcast_to(c, (n, 6)) if c.ndim == 1 else c


def hit_points(chi: FloatArray, alpha: FloatArray, ranges: FloatArray) -> FloatArray:
    """(4.8): z^m = p + R(psi, theta, phi) d_l d(alpha), (n, 3); chi is one pose (6,) or one per beam (n, 6)."""
    c = _poses(chi, len(alpha))
    r = rotations(c[:, 3], c[:, 4], c[:, 5])
    return c[:, :3] + np.einsum("nij,nj->ni", r, ranges[:, None] * beam_directions(alpha))


def hit_covariance(
    chi: FloatArray,
    alpha: FloatArray,
    ranges: FloatArray,
    sigma_chi: FloatArray,
    angle_sigma: float,
    range_sigma: float,
    eps: float = 1e-6,
) -> FloatArray:
    """(4.9): Sigma^m (n, 3, 3) of the hit points, from the pose covariance ((6, 6) or (n, 6, 6)), angle and
    range noise; the attitude columns of the pose Jacobian by central differences."""
    n = len(alpha)
    c = np.array(_poses(chi, n))
    j_x = np.zeros((n, 3, 6))
    j_x[:, :, :3] = np.eye(3)
    for k in range(3):
        dp, dm = c.copy(), c.copy()
        dp[:, 3 + k] += eps
        dm[:, 3 + k] -= eps
        j_x[:, :, 3 + k] = (hit_points(dp, alpha, ranges) - hit_points(dm, alpha, ranges)) / (2 * eps)
    r = rotations(c[:, 3], c[:, 4], c[:, 5])
    j_d = np.einsum("nij,nj->ni", r, beam_directions(alpha))  # dz/dd
    j_a = np.einsum(
        "nij,nj->ni", r, ranges[:, None] * np.column_stack([np.zeros(n), np.cos(alpha), np.sin(alpha)])
    )  # dz/dalpha
    sig = np.asarray(sigma_chi, dtype=float)
    cov = np.einsum("nij,jk,nlk->nil", j_x, sig, j_x) if sig.ndim == 2 else np.einsum("nij,njk,nlk->nil", j_x, sig, j_x)
    cov += angle_sigma**2 * np.einsum("ni,nj->nij", j_a, j_a) + range_sigma**2 * np.einsum("ni,nj->nij", j_d, j_d)
    return cov


def height_variance(cov_m: FloatArray, sigma_t: float) -> FloatArray:
    """(4.10): [sigma_t sigma_t 1] Sigma^m [sigma_t sigma_t 1]', per hit point."""
    v = np.array([sigma_t, sigma_t, 1.0])
    return np.einsum("i,nij,j->n", v, cov_m, v)


@dataclass
class Scan:
    """LiDAR returns: hit points from the estimated pose, their height variance, and (for checks) where
    the beams really hit."""

    points_m: FloatArray  # (n, 3)
    height_var_m2: FloatArray  # (n,)
    true_points_m: FloatArray  # (n, 3)


def scan(
    terrain: Terrain,
    lidar: Lidar,
    chi_true: FloatArray,
    chi_est: FloatArray,
    sigma_chi: FloatArray,
    alpha: FloatArray,
    sigma_t: float,
    rng: np.random.Generator,
) -> Scan:
    """Cast the beams from the true pose(s), add range and angle noise, and map them with the estimate(s).

    Poses are one (6,) for the chunk or one per beam (n, 6); ``sigma_chi`` (6, 6) or (n, 6, 6)."""
    n = len(alpha)
    ct, ce = _poses(chi_true, n), _poses(chi_est, n)
    rt = rotations(ct[:, 3], ct[:, 4], ct[:, 5])
    dirs_g = np.einsum("nij,nj->ni", rt, beam_directions(alpha))
    d = cast(terrain, ct[:, :3], dirs_g, lidar.d_min_m, lidar.d_max_m, lidar.step_m)
    ok = np.nonzero(np.isfinite(d))[0]
    a, d = alpha[ok], d[ok]
    true_pts = hit_points(ct[ok], a, d)
    d_meas = d + rng.normal(0.0, lidar.range_sigma_m, size=d.shape)
    a_meas = a + rng.normal(0.0, lidar.angle_sigma_rad, size=a.shape)
    keep = (d_meas >= lidar.d_min_m) & (d_meas <= lidar.d_max_m)
    ok, a_meas, d_meas, true_pts = ok[keep], a_meas[keep], d_meas[keep], true_pts[keep]
    est = ce[ok]
    sig = np.asarray(sigma_chi, dtype=float)
    sig = sig if sig.ndim == 2 else sig[ok]
    pts = hit_points(est, a_meas, d_meas)
    cov = hit_covariance(est, a_meas, d_meas, sig, lidar.angle_sigma_rad, lidar.range_sigma_m)
    return Scan(pts, height_variance(cov, sigma_t), true_pts)
