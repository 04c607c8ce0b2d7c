"""The rotating 2D LiDAR (Sec. 4.4, (4.8)-(4.10)): ray casting against the terrain, hit points
from the *estimated* pose, and their covariance condensed to a height variance.

The scan plane is the drone's body y-z plane (across the flight direction); the beam at angle
alpha points along d(alpha) = (0, sin alpha, -cos alpha) in the body frame (alpha = 0: straight
down).  Rays are cast against the bilinear terrain by marching at ``step_m`` from d_min to d_max
and refining the first crossing by bisection, all rays of a chunk at once (numpy); a ray that meets
the terrain behind a ridge stops there, so shadows arise by themselves.  Returns beyond the range
limits [d_min, d_max] are dropped.

- (4.8) z^m = p_hat + R(theta_hat) d_l d(alpha_meas): the hit point in the global frame;
- (4.9) Sigma^m = J_x Sigma^x J_x' + J_alpha sigma_alpha^2 J_alpha' + J_d sigma_d^2 J_d', with the
  Jacobians of (4.8) in the pose (position and attitude), the angle and the range;
- (4.10) Sigma_(z)^m = [sigma_t sigma_t 1] Sigma^m [sigma_t sigma_t 1]': horizontal errors become
  height errors through the terrain's slope statistics.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ddtp.drone.localisation import rotation
from ddtp.drone.terrain import Terrain

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Lidar:
    """Sensor parameters: rate, rotation, range limits, noise."""

    samples_per_s: float = 10_000.0
    revolutions_per_s: float = 10.0
    d_min_m: float = 0.5
    d_max_m: float = 12.0
    range_sigma_m: float = 0.02
    angle_sigma_rad: float = 0.002
    step_m: float = 0.05

    def angles(self, t0_s: float, n: int) -> tuple[FloatArray, FloatArray]:
        """Sample times and beam angles of n consecutive samples from t0."""
        t = t0_s + np.arange(n) / self.samples_per_s
        return t, np.mod(2 * np.pi * self.revolutions_per_s * t, 2 * np.pi)


def beam_directions(alpha: FloatArray) -> FloatArray:
    """d(alpha) in the body frame, (n, 3)."""
    return np.column_stack([np.zeros_like(alpha), np.sin(alpha), -np.cos(alpha)])


def cast(terrain: Terrain, origin: FloatArray, directions_g: FloatArray, d_min: float, d_max: float, step: float,
         bisections: int = 10) -> FloatArray:
    """Range to the first terrain crossing along each ray (nan: no hit within [d_min, d_max]); the
    march at ``step`` finds the first sample below the surface, bisection then refines the crossing."""
    d = np.asarray(directions_g, dtype=float)
    s = np.arange(d_min, d_max + step, step)
    pts = origin[None, None, :] + s[None, :, None] * d[:, None, :]          # (n, m, 3)
    h = terrain.height_at(pts[..., 0], pts[..., 1])
    inside = ((pts[..., 0] >= terrain.x0_m) & (pts[..., 0] <= terrain.x_m[-1])
              & (pts[..., 1] >= terrain.y0_m) & (pts[..., 1] <= terrain.y_m[-1]))
    gap = np.where(inside, pts[..., 2] - h, np.inf)                            # > 0 above the surface
    below = gap <= 0
    first = np.argmax(below, axis=1)
    hit = below[np.arange(len(d)), first] & (first > 0)
    out = np.full(len(d), np.nan)
    k = np.nonzero(hit)[0]
    i = first[k]
    lo, hi = s[i - 1].copy(), s[i].copy()
    o, dk = np.asarray(origin, dtype=float), d[k]
    for _ in range(bisections):  # the crossing lies in [lo, hi]: halve it (steep walls defeat a linear guess)
        mid = 0.5 * (lo + hi)
        q = o[None, :] + mid[:, None] * dk
        above = q[:, 2] > terrain.height_at(q[:, 0], q[:, 1])
        lo, hi = np.where(above, mid, lo), np.where(above, hi, mid)
    out[k] = 0.5 * (lo + hi)
    return out


def hit_points(chi: FloatArray, alpha: FloatArray, ranges: FloatArray) -> FloatArray:
    """(4.8): z^m = p + R(psi, theta, phi) d_l d(alpha), (n, 3)."""
    r = rotation(*chi[3:6])
    return chi[:3][None, :] + (ranges[:, None] * beam_directions(alpha)) @ r.T


def hit_covariance(chi: FloatArray, alpha: FloatArray, ranges: FloatArray, sigma_chi: FloatArray,
                   angle_sigma: float, range_sigma: float, eps: float = 1e-6) -> FloatArray:
    """(4.9): Sigma^m (n, 3, 3) of the hit points, from the pose covariance (6 x 6), angle and range noise."""
    n = len(alpha)
    j_x = np.zeros((n, 3, 6))
    j_x[:, :, :3] = np.eye(3)
    for k in range(3):  # attitude columns by central differences
        dp, dm = chi.copy(), chi.copy()
        dp[3 + k] += eps
        dm[3 + k] -= eps
        j_x[:, :, 3 + k] = (hit_points(dp, alpha, ranges) - hit_points(dm, alpha, ranges)) / (2 * eps)
    r = rotation(*chi[3:6])
    dirs = beam_directions(alpha)
    j_d = dirs @ r.T                                                              # dz/dd
    j_a = (ranges[:, None] * np.column_stack([np.zeros(n), np.cos(alpha), np.sin(alpha)])) @ r.T  # dz/dalpha
    cov = np.einsum("nij,jk,nlk->nil", j_x, sigma_chi, j_x)
    cov += angle_sigma**2 * np.einsum("ni,nj->nij", j_a, j_a) + range_sigma**2 * np.einsum("ni,nj->nij", j_d, j_d)
    return cov


def height_variance(cov_m: FloatArray, sigma_t: float) -> FloatArray:
    """(4.10): [sigma_t sigma_t 1] Sigma^m [sigma_t sigma_t 1]', per hit point."""
    v = np.array([sigma_t, sigma_t, 1.0])
    return np.einsum("i,nij,j->n", v, cov_m, v)


@dataclass
class Scan:
    """One chunk of LiDAR returns: hit points from the estimated pose and their height variance."""

    points_m: FloatArray        # (n, 3)
    height_var_m2: FloatArray   # (n,)
    true_points_m: FloatArray   # (n, 3) where the beams really hit (for checks)


def scan(terrain: Terrain, lidar: Lidar, chi_true: FloatArray, chi_est: FloatArray, sigma_chi: FloatArray,
         alpha: FloatArray, sigma_t: float, rng: np.random.Generator) -> Scan:
    """Cast the beams from the true pose, add range and angle noise, and map them with the estimate."""
    dirs_g = beam_directions(alpha) @ rotation(*chi_true[3:6]).T
    d = cast(terrain, np.asarray(chi_true[:3], dtype=float), dirs_g, lidar.d_min_m, lidar.d_max_m, lidar.step_m)
    ok = np.isfinite(d)
    a, d = alpha[ok], d[ok]
    true_pts = hit_points(np.asarray(chi_true, dtype=float), a, d)
    d_meas = d + rng.normal(0.0, lidar.range_sigma_m, size=d.shape)
    a_meas = a + rng.normal(0.0, lidar.angle_sigma_rad, size=a.shape)
    keep = (d_meas >= lidar.d_min_m) & (d_meas <= lidar.d_max_m)
    a_meas, d_meas, true_pts = a_meas[keep], d_meas[keep], true_pts[keep]
    est = np.asarray(chi_est, dtype=float)
    pts = hit_points(est, a_meas, d_meas)
    cov = hit_covariance(est, a_meas, d_meas, sigma_chi, lidar.angle_sigma_rad, lidar.range_sigma_m)
    return Scan(pts, height_variance(cov, sigma_t), true_pts)
