"""Kinematic time-optimal traversal of a path under per-axis velocity and acceleration limits.

No dynamics model is involved: the model-free baseline of Table 2.2 and Fig. 2.11 ("time-optimal",
the input a machine builder would send without a model), the time law of stage 1's initial guess,
and the sizing of the test geometries (a letter at a_max = 1 m/s^2 takes 0.5-1.5 s).

The path.  A contour is a polyline; its curvature lives in its vertices, so finite differences
on a grid finer than the vertices put all of it into spikes, and the time then depends on the
grid (a circle of 256 vertices took 1.70 s at a 20 µm grid and 0.71 s at 100 µm).  The path here
is the C^2 cubic spline through the vertices (:func:`smooth_path`), parameterised by the
polyline's arc length s, with segments longer than twice the median spacing split first so that
a straight stays straight (no spline bulge next to a corner).  Its distance to the polyline is
well below a micrometre on smooth shapes and a few micrometres at a letter's corners.

The time law.  With u = s_dot^2 the per-axis limits on gamma(t) = Xi(s(t)) read, for j in {x, y},

    |Xi'_j(s) s_ddot + Xi''_j(s) u| <= a_max,     u Xi'_j(s)^2 <= v_max^2,

and the minimum-time u(s) from rest to rest is TOPP-RA's (Pham & Pham, IEEE T-RO 2018: reachability
analysis, one small LP per grid point), from the ``toppra`` package, with the constraints at both ends
of every grid interval (its "interpolation" discretisation) and s_ddot constant on each interval.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import CubicSpline

from ddtp.errors import GeometryError
from ddtp.geometry.contour import Contour

FloatArray = NDArray[np.float64]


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


CORNER_DEG = 30.0  # a vertex that turns the polyline by more than this is a corner, not a sample of a curve


def _loop(contour: Contour) -> FloatArray:
    """The vertices in order, a closed contour's first repeated at the end."""
    v = contour.vertices
    return np.vstack([v, v[:1]]) if contour.closed else v


def _turning(loop: FloatArray) -> FloatArray:
    """The turning angle [rad] at each interior vertex of a vertex sequence."""
    seg = np.diff(loop, axis=0)
    d_in, d_out = seg[:-1], seg[1:]
    cos = np.sum(d_in * d_out, axis=1) / (np.linalg.norm(d_in, axis=1) * np.linalg.norm(d_out, axis=1))
    return np.arccos(np.clip(cos, -1.0, 1.0))


def _spacing(s: FloatArray) -> float:
    """The median spacing of the knots at arc lengths ``s``, metres."""
    return float(np.median(np.diff(s)))


@dataclass(frozen=True)
class SmoothPath:
    """Xi(s), the contour as C^2 cubic pieces (scipy's ``CubicSpline``) that meet at its corners.

    ``breaks``: the arc lengths where the pieces meet (0 and S included); piece i runs over
    [breaks[i], breaks[i + 1]] through the polyline's vertices there, at their arc lengths."""

    breaks: FloatArray
    pieces: tuple[CubicSpline, ...]
    periodic: bool = False  # one periodic piece: a closed contour without corners

    def __call__(self, s: FloatArray, nu: int = 0) -> FloatArray:
        """Xi (``nu`` 0), Xi' (1) or Xi'' (2) at arc lengths ``s``; at a corner, the piece that starts there."""
        s = np.asarray(s, dtype=float)
        i = np.clip(np.searchsorted(self.breaks, s, side="right") - 1, 0, len(self.pieces) - 1)
        out = np.empty((*s.shape, 2))
        for k in np.unique(i):
            out[i == k] = self.pieces[k](s[i == k], nu)
        return out


def smooth_path(contour: Contour, corner_deg: float = CORNER_DEG) -> SmoothPath:
    """The smooth path through a polyline.

    The knots are the vertices; the path is split at its corners (turning angle above ``corner_deg``; a closed
    contour also at Xi(0), where it starts and stops); each piece is the not-a-knot cubic spline through
    its knots at their arc lengths, after knot intervals longer than twice the median one are split
    evenly (so that a straight stays straight next to a curve).  A closed contour without corners is one
    periodic spline.  The arc lengths are the polyline's, so ``contour.point_at(s)`` and the path
    agree at every vertex.  A polyline's kinks are the path's: a curve densified linearly between
    coarse points (as an airfoil's .dat points are) turns at those points, and the time law slows there.
    A reference sampled from the profile (:func:`ddtp.geometry.references.from_profile`) follows the
    polyline itself, which between its vertices lies within a micrometre of this path on the test cases;
    at a kink it turns at once where the path turns over a few micrometres, so its acceleration at the
    input rate may exceed the limit there by a little (finite differences on the polyline, which this
    replaced, exceeded it several times over)."""
    pts = _loop(contour)
    s_v = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    step = 2.0 * _spacing(s_v)
    corners = 1 + np.flatnonzero(_turning(pts) > np.radians(corner_deg))
    # a closed contour turns at Xi(0) too (between its closing segment and its first): a corner there
    # ends the path like any other, and a periodic spline would round it off
    closing = contour.closed and _turning(np.vstack([pts[-2:], pts[1:2]]))[0] > np.radians(corner_deg)
    periodic = contour.closed and len(corners) == 0 and not closing
    ends = np.concatenate([[0], corners, [len(pts) - 1]])
    pieces = []
    for i0, i1 in zip(ends[:-1], ends[1:]):
        xs, ss = [pts[i0 : i0 + 1]], [s_v[i0 : i0 + 1]]
        for k in range(i0, i1):  # the piece's knot intervals, the long ones split
            m = max(1, int(np.ceil((s_v[k + 1] - s_v[k]) / step)))
            f = np.arange(1, m + 1) / m
            xs.append(pts[k] + f[:, None] * (pts[k + 1] - pts[k]))
            ss.append(s_v[k] + f * (s_v[k + 1] - s_v[k]))
        pieces.append(CubicSpline(np.concatenate(ss), np.vstack(xs), bc_type="periodic" if periodic else "not-a-knot"))
    return SmoothPath(s_v[ends].astype(float), tuple(pieces), periodic)


def time_optimal_profile(contour: Contour, a_max: float, v_max: float, ds: float = 5e-5) -> KinematicProfile:
    """Minimum-time traversal from rest to rest under per-axis limits (TOPP-RA on :func:`smooth_path`).

    At a corner the direction of motion jumps, so every axis whose velocity would jump must be at
    rest there: each piece between corners is traversed from rest to rest.

    Parameters
    ----------
    contour
        The path Xi(s); closed contours are traversed once, starting and ending at Xi(0).
    a_max
        Per-axis acceleration limit, m/s^2.
    v_max
        Per-axis velocity limit, m/s.
    ds
        Largest arc-length grid spacing, metres; each piece's grid is made finer where its knots are
        (a quarter of its median knot spacing), so that a tight turn is resolved.

    Returns
    -------
    KinematicProfile
    """
    if a_max <= 0 or v_max <= 0:
        raise ValueError(f"a_max and v_max must be positive, got {a_max}, {v_max}")
    if ds <= 0:
        raise ValueError(f"ds must be positive, got {ds}")
    import toppra  # noqa: PLC0415 - 2.5 s to import (matplotlib); only the callers pay it
    import toppra.algorithm
    import toppra.constraint

    logging.getLogger("toppra").setLevel(logging.WARNING)
    path = smooth_path(contour)
    limits = [
        toppra.constraint.JointVelocityConstraint(np.array([v_max, v_max])),
        toppra.constraint.JointAccelerationConstraint(
            np.array([a_max, a_max]), discretization_scheme=toppra.constraint.DiscretizationType.Interpolation
        ),
    ]
    s_all, sd_all, t_all = [np.zeros(1)], [np.zeros(1)], [np.zeros(1)]
    for (s0, s1), piece in zip(zip(path.breaks[:-1], path.breaks[1:]), path.pieces):
        h = min(ds, _spacing(piece.x) / 4.0)  # each piece its own: a short chamfer does not refine the rest
        grid = np.linspace(s0, s1, max(int(np.ceil((s1 - s0) / h)) + 1, 3))
        knots = piece.x  # toppra's spline type, built on the same knots and conditions: the same spline
        bc = "periodic" if path.periodic else "not-a-knot"
        problem = toppra.algorithm.TOPPRA(
            limits, toppra.SplineInterpolator(knots, piece(knots), bc_type=bc), gridpoints=grid
        )
        _, sd, _ = problem.compute_parameterization(0.0, 0.0)
        if sd is None or not np.all(np.isfinite(sd)):
            raise GeometryError(
                f"contour '{contour.name}': no time law from rest to rest at a_max {a_max}, v_max {v_max}"
            )
        sd = np.maximum(sd, 0.0)
        dt = 2.0 * np.diff(grid) / np.maximum(sd[:-1] + sd[1:], 1e-12)  # s_ddot constant on each interval
        s_all.append(grid[1:])
        sd_all.append(sd[1:])
        t_all.append(t_all[-1][-1] + np.cumsum(dt))
    return KinematicProfile(s=np.concatenate(s_all), speed=np.concatenate(sd_all), t=np.concatenate(t_all))
