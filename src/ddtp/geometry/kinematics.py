"""Kinematic time-optimal traversal of a path under per-axis velocity and acceleration limits.

No dynamics model is involved: this is the "forward-backward pass" (numerical integration of the
phase-plane limit curves, Bobrow/Shin-McKay style) on a dense arc-length grid.  It is used to
size the test geometries (a letter at a_max = 1 m/s^2 should take 0.5-1.5 s) and later as the
model-free baseline reference.  Written by hand because the per-axis box constraints on
gamma'' = Xi'(s) s_ddot + Xi''(s) s_dot^2 are all it needs; toppra would do the same job with a
compiled dependency.

With u = s_dot^2 the per-axis constraints read, for j in {x, y},

    |Xi'_j(s) u'/2 + Xi''_j(s) u| <= a_max,     u |Xi'_j(s)|^2 <= v_max^2 .
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ddtp.geometry.contour import Contour

FloatArray = NDArray[np.float64]

_EPS_TANGENT = 1e-9


@dataclass(frozen=True)
class KinematicProfile:
    """A time parameterisation s(t) of a contour.

    Attributes
    ----------
    s : (K,) array
        Arc-length grid, metres.
    speed : (K,) array
        Path speed s_dot at each grid point, m/s.
    t : (K,) array
        Time at which each grid point is reached, seconds.
    """

    s: FloatArray
    speed: FloatArray
    t: FloatArray

    @property
    def duration(self) -> float:
        """Total traversal time T in seconds."""
        return float(self.t[-1])

    def s_of_t(self, t: NDArray[np.float64]) -> FloatArray:
        """Arc length reached at times ``t`` (seconds), clipped to [0, T]."""
        return np.interp(np.clip(t, 0.0, self.duration), self.t, self.s)


def _sddot_bounds(d1: FloatArray, d2: FloatArray, u: FloatArray, a_max: float) -> tuple[FloatArray, FloatArray]:
    """Interval [lo, hi] of admissible s_ddot at squared speed u (empty where lo > hi)."""
    lo = np.full(u.shape, -np.inf)
    hi = np.full(u.shape, np.inf)
    for j in range(2):
        dj, ddj = d1[:, j], d2[:, j]
        c = ddj * u
        pos = dj > _EPS_TANGENT
        neg = dj < -_EPS_TANGENT
        flat = ~(pos | neg)
        with np.errstate(divide="ignore", invalid="ignore"):
            lo_j = np.where(pos, (-a_max - c) / dj, np.where(neg, (a_max - c) / dj, -np.inf))
            hi_j = np.where(pos, (a_max - c) / dj, np.where(neg, (-a_max - c) / dj, np.inf))
        # a direction with no tangent component still feels the centripetal term
        bad = flat & (np.abs(c) > a_max)
        lo_j = np.where(bad, np.inf, lo_j)
        hi_j = np.where(bad, -np.inf, hi_j)
        lo = np.maximum(lo, lo_j)
        hi = np.minimum(hi, hi_j)
    return lo, hi


def time_optimal_profile(contour: Contour, a_max: float, v_max: float, ds: float = 5e-5) -> KinematicProfile:
    """Minimum-time traversal from rest to rest under per-axis limits.

    Parameters
    ----------
    contour
        The path Xi(s); closed contours are traversed once, starting and ending at Xi(0).
    a_max
        Per-axis acceleration limit, m/s^2.
    v_max
        Per-axis velocity limit, m/s.
    ds
        Arc-length grid spacing, metres.

    Returns
    -------
    KinematicProfile
    """
    if a_max <= 0 or v_max <= 0:
        raise ValueError(f"a_max and v_max must be positive, got {a_max}, {v_max}")
    n = max(int(np.ceil(contour.length / ds)) + 1, 3)
    s = np.linspace(0.0, contour.length, n)
    h = s[1] - s[0]
    p = contour.point_at(s)
    if contour.closed:
        ext = np.vstack([contour.point_at(-h), p, contour.point_at(contour.length + h)])
        d1 = (ext[2:] - ext[:-2]) / (2 * h)
        d2 = (ext[2:] - 2 * ext[1:-1] + ext[:-2]) / h**2
    else:
        d1 = np.gradient(p, h, axis=0)
        d2 = np.gradient(d1, h, axis=0)
    norm = np.linalg.norm(d1, axis=1, keepdims=True)
    d1 = d1 / np.where(norm > 0, norm, 1.0)

    # maximum-velocity curve: largest u with a non-empty s_ddot interval, by bisection
    u_v = v_max**2 / np.maximum(np.max(d1**2, axis=1), 1e-12)
    lo_u = np.zeros(n)
    hi_u = u_v.copy()
    lo0, hi0 = _sddot_bounds(d1, d2, hi_u, a_max)
    ok = lo0 <= hi0
    lo_u[ok] = hi_u[ok]
    for _ in range(60):
        mid = 0.5 * (lo_u + hi_u)
        l, r = _sddot_bounds(d1, d2, mid, a_max)
        feas = l <= r
        lo_u = np.where(feas, mid, lo_u)
        hi_u = np.where(feas, hi_u, mid)
    u_max = np.where(ok, u_v, lo_u)

    u = u_max.copy()
    u[0] = 0.0
    u[-1] = 0.0
    # forward pass: maximum acceleration from rest
    for k in range(n - 1):
        _, hi = _sddot_bounds(d1[k : k + 1], d2[k : k + 1], u[k : k + 1], a_max)
        u[k + 1] = min(u[k + 1], u[k] + 2.0 * h * max(float(hi[0]), 0.0))
    # backward pass: maximum deceleration into rest
    for k in range(n - 1, 0, -1):
        lo, _ = _sddot_bounds(d1[k : k + 1], d2[k : k + 1], u[k : k + 1], a_max)
        u[k - 1] = min(u[k - 1], u[k] - 2.0 * h * min(float(lo[0]), 0.0))
    speed = np.sqrt(np.maximum(u, 0.0))
    dt = 2.0 * h / np.maximum(speed[:-1] + speed[1:], 1e-12)
    t = np.concatenate([[0.0], np.cumsum(dt)])
    return KinematicProfile(s=s, speed=speed, t=t)
