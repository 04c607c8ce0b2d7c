"""The rotating 2D LiDAR (Sec. 4.4, (4.8)-(4.10)): ray casting against the terrain, hit points
from the *estimated* pose, and their covariance condensed to a height variance.

The scan plane is the drone's body y-z plane (across the flight direction); the beam at angle
alpha points along d(alpha) = (0, sin alpha, -cos alpha) in the body frame (alpha = 0: straight
down).  Rays are cast against the bilinear terrain by marching at ``step_m`` from d_min to d_max
and refining the first crossing by bisection, ray by ray in one compiled pass (numba; a flight casts
some 10^6 rays, each from its own pose); the march runs only inside the slab min h <= z <= max h, where a crossing can be.  A ray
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

import numba
import numpy as np
from numpy.typing import NDArray

from ddtp.bounds import bounded
from ddtp.drone.localisation import rotation_into
from ddtp.drone.terrain import Terrain, bilinear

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
    leaves D before crossing has no return.  One compiled pass over the rays (:func:`_cast`)."""
    d = np.ascontiguousarray(directions_g, dtype=float)
    o = np.ascontiguousarray(np.broadcast_to(np.asarray(origin, dtype=float), (len(d), 3)))
    out = np.full(len(d), np.nan)
    _cast(*terrain.grid_args(), o, d, float(d_min), float(d_max), float(step), int(bisections), out)
    return out


@numba.njit(cache=True)
def _cast(heights, dx, dy, x0, y0, origins, dirs, d_min, d_max, step, bisections, out):  # pragma: no cover
    """:func:`cast` ray by ray: the march runs only inside the slab min h <= z <= max h (from a step
    above it to a step below it, within [d_min, d_max]); outside D the gap is +inf (no crossing)."""
    h_lo, h_hi = heights.min(), heights.max()
    ny, nx = heights.shape
    x_max, y_max = x0 + dx * (nx - 1), y0 + dy * (ny - 1)
    for r in range(dirs.shape[0]):
        ox, oy, oz = origins[r, 0], origins[r, 1], origins[r, 2]
        ux, uy, uz = dirs[r, 0], dirs[r, 1], dirs[r, 2]
        if uz < 0:
            t_enter, t_exit = (h_hi - oz) / uz, (h_lo - oz) / uz
        elif uz > 0:
            t_enter, t_exit = (h_lo - oz) / uz, (h_hi - oz) / uz
        else:  # level: the whole ray or none of it lies in the slab
            t_enter = -np.inf if h_lo <= oz <= h_hi else np.inf
            t_exit = np.inf
        t0 = max(d_min, t_enter - step)  # a step above the slab, so a ray entering it on a top is caught
        t1 = min(d_max, t_exit + step)  # past the slab by a step: rounding at z = min h must not lose the hit
        if not t0 <= t1 or not _gap(heights, dx, dy, x0, y0, x_max, y_max, ox, oy, oz, ux, uy, uz, t0) > 0:
            continue  # no slab within range, or the ray starts at or below the surface: no return
        prev = t0
        while True:
            t = min(prev + step, t1)
            if _gap(heights, dx, dy, x0, y0, x_max, y_max, ox, oy, oz, ux, uy, uz, t) <= 0:
                a, b = prev, t
                for _ in range(bisections):  # the crossing lies in [a, b]: halve it (steep walls defeat a linear guess)
                    mid = 0.5 * (a + b)
                    if _gap(heights, dx, dy, x0, y0, x_max, y_max, ox, oy, oz, ux, uy, uz, mid) > 0:
                        a = mid
                    else:
                        b = mid
                out[r] = 0.5 * (a + b)
                break
            if not t < t1:
                break
            prev = t


@numba.njit(cache=True, inline="always")
def _gap(heights, dx, dy, x0, y0, x_max, y_max, ox, oy, oz, ux, uy, uz, t):  # pragma: no cover - compiled
    """Height of the ray's point at range t above the terrain; +inf outside D."""
    x, y = ox + t * ux, oy + t * uy
    if not (x0 <= x <= x_max and y0 <= y <= y_max):
        return np.inf
    return oz + t * uz - bilinear(heights, dx, dy, x0, y0, x, y)


def _poses(chi: FloatArray, n: int) -> FloatArray:
    c = np.asarray(chi, dtype=float)
    return np.ascontiguousarray(np.broadcast_to(c, (n, 6)) if c.ndim == 1 else c)


def hit_points(chi: FloatArray, alpha: FloatArray, ranges: FloatArray) -> FloatArray:
    """(4.8): z^m = p + R(psi, theta, phi) d_l d(alpha), (n, 3); chi is one pose (6,) or one per beam (n, 6)."""
    a = np.ascontiguousarray(alpha, dtype=float)
    out = np.empty((len(a), 3))
    _hit_points(_poses(chi, len(a)), a, np.ascontiguousarray(ranges, dtype=float), out)
    return out


@numba.njit(cache=True)
def _hit_point(chi, alpha, d, r, out):  # pragma: no cover - compiled
    """(4.8) for one beam: out = p + R(psi, theta, phi) d (0, sin alpha, -cos alpha); r: a (3, 3) buffer."""
    rotation_into(chi[3], chi[4], chi[5], r)
    by, bz = d * np.sin(alpha), -d * np.cos(alpha)
    for i in range(3):
        out[i] = chi[i] + r[i, 1] * by + r[i, 2] * bz


@numba.njit(cache=True)
def _hit_points(chi, alpha, ranges, out):  # pragma: no cover - compiled
    r = np.empty((3, 3))
    for k in range(alpha.shape[0]):
        _hit_point(chi[k], alpha[k], ranges[k], r, out[k])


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
    range noise; the attitude columns of the pose Jacobian by central differences (``eps``)."""
    a = np.ascontiguousarray(alpha, dtype=float)
    n = len(a)
    sig = np.asarray(sigma_chi, dtype=float)
    sig = np.ascontiguousarray(np.broadcast_to(sig, (n, 6, 6)) if sig.ndim == 2 else sig)
    out = np.empty((n, 3, 3))
    _hit_covariance(
        _poses(chi, n), a, np.ascontiguousarray(ranges, dtype=float), sig, angle_sigma, range_sigma, eps, out,
        np.empty((n, 3)),
    )  # fmt: skip
    return out


@numba.njit(cache=True)
def _hit_covariance(chi, alpha, ranges, sigma_chi, angle_sigma, range_sigma, eps, out, dz_datt):  # pragma: no cover
    """(4.9) beam by beam: J_x = [I | dz/d(psi, theta, phi)], J_alpha = R d_l (0, cos a, sin a),
    J_d = R (0, sin a, -cos a); Sigma^m = J_x Sigma^x J_x' + sigma_a^2 J_a J_a' + sigma_d^2 J_d J_d'.
    ``dz_datt`` (n, 3) gets J_x's attitude columns of the height row."""
    j_x, js = np.zeros((3, 6)), np.empty((3, 6))
    up, dn, c, j_a, j_d = np.empty(3), np.empty(3), np.empty(6), np.empty(3), np.empty(3)
    r = np.empty((3, 3))
    for i in range(3):
        j_x[i, i] = 1.0
    for n in range(alpha.shape[0]):
        a, d = alpha[n], ranges[n]
        for k in range(3):
            c[:] = chi[n]
            c[3 + k] += eps
            _hit_point(c, a, d, r, up)
            c[3 + k] -= 2 * eps
            _hit_point(c, a, d, r, dn)
            for i in range(3):
                j_x[i, 3 + k] = (up[i] - dn[i]) / (2 * eps)
            dz_datt[n, k] = j_x[2, 3 + k]
        rotation_into(chi[n, 3], chi[n, 4], chi[n, 5], r)
        ca, sa = np.cos(a), np.sin(a)
        for i in range(3):
            j_d[i] = r[i, 1] * sa - r[i, 2] * ca
            j_a[i] = d * (r[i, 1] * ca + r[i, 2] * sa)
        s = sigma_chi[n]
        for i in range(3):  # J_x Sigma^x
            for q in range(6):
                acc = 0.0
                for p in range(6):
                    acc += j_x[i, p] * s[p, q]
                js[i, q] = acc
        for i in range(3):
            for j in range(3):
                acc = 0.0
                for q in range(6):
                    acc += js[i, q] * j_x[j, q]
                out[n, i, j] = acc + angle_sigma**2 * j_a[i] * j_a[j] + range_sigma**2 * j_d[i] * j_d[j]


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
    beams: NDArray[np.intp]  # (n,) which of the chunk's beams each return is
    dz_datt: FloatArray  # (n, 3) dz^m / d(psi, theta, phi) at the estimated pose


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
    dirs_g = hit_points(np.column_stack([np.zeros((n, 3)), ct[:, 3:]]), alpha, np.ones(n))  # R(chi) d(alpha)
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
    sig = np.ascontiguousarray(np.broadcast_to(sig, (len(ok), 6, 6)) if sig.ndim == 2 else sig)
    cov, dz_datt = np.empty((len(ok), 3, 3)), np.empty((len(ok), 3))
    _hit_covariance(
        np.ascontiguousarray(est), a_meas, d_meas, sig, lidar.angle_sigma_rad, lidar.range_sigma_m, 1e-6, cov, dz_datt
    )
    return Scan(pts, height_variance(cov, sigma_t), true_pts, ok, dz_datt)
