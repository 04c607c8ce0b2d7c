"""Planning (Sec. 4.5): the feasible set at the flight altitude and yaw, the planner's model of what a
segment's scan adds, and three planners on one budget (n steps).

- :class:`FreeSpace`: C_free (4.7) on a lattice at fixed z and yaw: q_pos > tau, inside the flight box,
  outside the no-fly rectangles, enough features; with Sigma^chi (4.6) at every lattice point.
- :class:`ScanPredictor`: the thesis's planning assumptions 1-4: a flat surface at the nominal height
  h_0 (so d_l is known), the LiDAR's rotation decoupled from the motion, no shadows, discrete
  waypoints.  A segment's scan is a few nominal revolutions along it, each beam weighted by the
  samples it stands for; its information (precision, 1/R per (4.15)) adds to the grid's.  The
  predicted volume variance is the grid form of (4.14c), A^2 sum 1 / precision.
- :class:`SquareWave`: the fixed lawnmower over a rectangle, resampled at equal arc length.
- :class:`Greedy` (4.16): the next waypoint on the circle of radius R (the thesis's ball; on its rim,
  so every planner flies steps of one length), in C_free along the whole segment, that *minimises*
  the predicted sigma^V (the thesis writes arg max; minimising is what its text means).
- :class:`RecedingHorizon` (the thesis's future work): a beam search over H steps ahead, B best
  partial plans kept at each depth, scored by the predicted sigma^V at the horizon; the first step of
  the best plan is flown, then it plans again from the fused map.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ddtp.drone.fusion import HeightGrid
from ddtp.drone.lidar import Lidar, height_variance, hit_covariance, hit_points
from ddtp.drone.localisation import Camera, FlightBox, q_pos_map
from ddtp.errors import ArgumentError, PlanningError

FloatArray = NDArray[np.float64]


@dataclass
class FreeSpace:
    """C_free (4.7) at altitude z and yaw on the lattice xs x ys."""

    xs: FloatArray
    ys: FloatArray
    q: FloatArray  # q_pos (ny, nx), 0 where too few features
    sigma: FloatArray  # Sigma^chi (ny, nx, 6, 6), 1e6 * identity where unobservable
    tau: float
    box: FlightBox
    no_fly: list[tuple[float, float, float, float]]
    z: float
    yaw: float

    def q_at(self, xy: FloatArray) -> FloatArray:
        """q_pos at points: the least of the lattice nodes around each (between nodes the fix is taken
        to be no better than the worst of them); 0 outside the lattice."""
        p = np.atleast_2d(np.asarray(xy, dtype=float))
        fx = (p[:, 0] - self.xs[0]) / (self.xs[1] - self.xs[0])
        fy = (p[:, 1] - self.ys[0]) / (self.ys[1] - self.ys[0])
        inside = (fx >= 0) & (fx <= len(self.xs) - 1) & (fy >= 0) & (fy <= len(self.ys) - 1)
        fx, fy = np.round(fx, 9), np.round(fy, 9)  # a point on a node (up to rounding) takes that node alone
        j0 = np.clip(np.floor(fx).astype(int), 0, len(self.xs) - 1)
        i0 = np.clip(np.floor(fy).astype(int), 0, len(self.ys) - 1)
        j1 = np.clip(np.ceil(fx).astype(int), 0, len(self.xs) - 1)
        i1 = np.clip(np.ceil(fy).astype(int), 0, len(self.ys) - 1)
        q = np.minimum(np.minimum(self.q[i0, j0], self.q[i0, j1]), np.minimum(self.q[i1, j0], self.q[i1, j1]))
        return np.where(inside, q, 0.0)

    def free(self, xy: FloatArray) -> NDArray[np.bool_]:
        p = np.atleast_2d(np.asarray(xy, dtype=float))
        ok = (
            (p[:, 0] >= self.box.x[0])
            & (p[:, 0] <= self.box.x[1])
            & (p[:, 1] >= self.box.y[0])
            & (p[:, 1] <= self.box.y[1])
            & (self.box.z[0] <= self.z <= self.box.z[1])
        )
        for x0, x1, y0, y1 in self.no_fly:
            ok &= ~((p[:, 0] >= x0) & (p[:, 0] <= x1) & (p[:, 1] >= y0) & (p[:, 1] <= y1))
        return ok & (self.q_at(p) > self.tau)

    def segment_free(self, a: FloatArray, b: FloatArray, checks: int = 8) -> bool:
        s = np.linspace(0.0, 1.0, checks + 1)[:, None]
        return bool(np.all(self.free(a + s * (np.asarray(b) - a))))

    def sigma_at(self, xy: FloatArray) -> FloatArray:
        """Sigma^chi at the nearest lattice point, (n, 6, 6)."""
        p = np.atleast_2d(xy)
        j = np.clip(np.rint((p[:, 0] - self.xs[0]) / (self.xs[1] - self.xs[0])).astype(int), 0, len(self.xs) - 1)
        i = np.clip(np.rint((p[:, 1] - self.ys[0]) / (self.ys[1] - self.ys[0])).astype(int), 0, len(self.ys) - 1)
        return self.sigma[i, j]

    def fraction_free(self) -> float:
        xx, yy = np.meshgrid(self.xs, self.ys)
        return float(self.free(np.column_stack([xx.ravel(), yy.ravel()])).mean())


def check_start(free: FreeSpace, start_xy: FloatArray | list[float]) -> None:
    """Refuse a start ``start_xy`` (x, y) m outside C_free (``start_xy``)."""
    start = np.asarray(start_xy, dtype=float)
    if not free.free(start)[0]:
        raise ArgumentError("start_xy", f"start ({start[0]:.2f}, {start[1]:.2f}) m lies outside C_free")


def free_space(
    camera: Camera,
    features_g: FloatArray,
    xs: FloatArray,
    ys: FloatArray,
    z: float,
    yaw: float,
    box: FlightBox,
    no_fly: list,
    tau: float,
    min_features: int,
) -> FreeSpace:
    """Sigma^chi (4.6) and q_pos at every lattice point (Fig. 4.5, right), and C_free (4.7) from them."""
    q, sig = q_pos_map(camera, features_g, xs, ys, z, yaw, min_features)
    return FreeSpace(
        np.asarray(xs, float),
        np.asarray(ys, float),
        q,
        sig,
        float(tau),
        box,
        [tuple(map(float, r)) for r in no_fly],
        float(z),
        float(yaw),
    )


class ScanPredictor:
    """The information a straight segment's scan adds to the grid, under the planning assumptions 1-4."""

    def __init__(
        self,
        grid: HeightGrid,
        lidar: Lidar,
        free: FreeSpace,
        nominal_height_m: float,
        sigma_t: float,
        segment_s: float,
        positions: int = 8,
        beams: int = 48,
    ) -> None:
        self.grid, self.free, self.sigma_t = grid, free, sigma_t
        depth = free.z - nominal_height_m
        if depth <= lidar.d_min_m:
            raise ArgumentError(
                "free",
                f"drone altitude {free.z} m is within d_min of the nominal surface {nominal_height_m} m",
            )
        a_max = np.arccos(min(depth / lidar.d_max_m, 1.0))  # beams that reach the flat surface within d_max
        edges = np.linspace(-a_max, a_max, beams + 1)
        self.alpha = 0.5 * (edges[1:] + edges[:-1])
        self.ranges = depth / np.cos(self.alpha)
        # each nominal beam stands for the samples in its angle bin over 1/positions of the segment
        self.weight = segment_s / positions * lidar.samples_per_s * (edges[1] - edges[0]) / (2 * np.pi)
        self.positions, self.lidar = positions, lidar
        self.area = float((grid.x_m[1] - grid.x_m[0]) * (grid.y_m[1] - grid.y_m[0]))

    def info(self, a: FloatArray, b: FloatArray) -> FloatArray:
        """Precision added at every grid point by flying a -> b (flat nominal surface, no shadows)."""
        s = (np.arange(self.positions) + 0.5) / self.positions
        xy = np.asarray(a, float) + s[:, None] * (np.asarray(b, float) - np.asarray(a, float))
        sig = self.free.sigma_at(xy)
        nb = len(self.alpha)
        chi = np.zeros((len(xy) * nb, 6))
        chi[:, :2] = np.repeat(xy, nb, axis=0)
        chi[:, 2], chi[:, 3] = self.free.z, self.free.yaw
        alpha, ranges = np.tile(self.alpha, len(xy)), np.tile(self.ranges, len(xy))
        pts = hit_points(chi, alpha, ranges)
        hv = height_variance(
            hit_covariance(
                chi, alpha, ranges, np.repeat(sig, nb, axis=0), self.lidar.angle_sigma_rad, self.lidar.range_sigma_m
            ),
            self.sigma_t,
        )
        return self.grid.information(pts, hv) * self.weight

    def sigma_v(self, precision: FloatArray) -> float:
        """The grid form of (4.14c): A sqrt(sum 1 / precision)."""
        return float(self.area * np.sqrt(np.sum(1.0 / precision)))


def _headings(n: int) -> FloatArray:
    return 2 * np.pi * np.arange(n) / n


class SquareWave:
    """Legs along x across the rectangle (the LiDAR's scan plane is across them), ``legs`` of them evenly
    spaced in y, from ``start`` (if it is not the first corner, the way there is part of the pattern),
    resampled at equal arc length into ``steps`` waypoints."""

    name = "square_wave"

    def __init__(
        self, rect: tuple[float, float, float, float], legs: int, steps: int, start: tuple[float, float] | None = None
    ) -> None:
        x0, x1, y0, y1 = rect
        if legs < 2:
            raise ArgumentError("legs", f"a square wave needs >= 2 legs, got {legs}")
        if steps < 1:
            raise ArgumentError("steps", f"a square wave needs >= 1 step, got {steps}")
        ys = np.linspace(y0, y1, legs)
        corners = [] if start is None or np.allclose(start, (x0, y0)) else [tuple(start)]
        for k, y in enumerate(ys):
            a, b = (x0, x1) if k % 2 == 0 else (x1, x0)
            corners += [(a, y), (b, y)]
        poly = np.array(corners)
        seg = np.linalg.norm(np.diff(poly, axis=0), axis=1)
        s = np.concatenate([[0.0], np.cumsum(seg)])
        self.length_m = float(s[-1])
        self.step_m = self.length_m / steps
        t = np.linspace(0.0, self.length_m, steps + 1)
        self.waypoints = np.column_stack([np.interp(t, s, poly[:, 0]), np.interp(t, s, poly[:, 1])])

    @property
    def start(self) -> FloatArray:
        return self.waypoints[0]

    def check(self, free: FreeSpace) -> None:
        for a, b in zip(self.waypoints[:-1], self.waypoints[1:]):
            if not free.segment_free(a, b):
                raise ArgumentError(
                    "rect",
                    f"square wave leaves C_free between ({a[0]:.1f}, {a[1]:.1f}) and ({b[0]:.1f}, {b[1]:.1f}) m",
                )

    def next(self, k: int, here: FloatArray, precision: FloatArray) -> FloatArray:
        return self.waypoints[k + 1]


class Greedy:
    """(4.16): the next waypoint at distance R, in C_free, minimising the predicted sigma^V."""

    name = "greedy"

    def __init__(self, predictor: ScanPredictor, radius_m: float, headings: int) -> None:
        self.pred, self.radius, self.theta = predictor, float(radius_m), _headings(headings)

    def candidates(self, here: FloatArray) -> list[FloatArray]:
        out = []
        for th in self.theta:
            b = here + self.radius * np.array([np.cos(th), np.sin(th)])
            if self.pred.free.segment_free(here, b):
                out.append(b)
        if not out:
            raise PlanningError(
                f"no waypoint within R = {self.radius} m of ({here[0]:.1f}, {here[1]:.1f}) lies in C_free",
            )
        return out

    def next(self, k: int, here: FloatArray, precision: FloatArray) -> FloatArray:
        cands = self.candidates(here)
        scores = [self.pred.sigma_v(precision + self.pred.info(here, b)) for b in cands]
        return cands[int(np.argmin(scores))]


class RecedingHorizon(Greedy):
    """Beam search H steps ahead (B plans kept per depth); fly the first step of the best, replan."""

    name = "receding_horizon"

    def __init__(self, predictor: ScanPredictor, radius_m: float, headings: int, horizon: int, beam: int) -> None:
        super().__init__(predictor, radius_m, headings)
        for arg, v in (("horizon", horizon), ("beam", beam)):
            if v < 1:
                raise ArgumentError(arg, f"the receding horizon needs {arg} >= 1, got {v}")
        self.horizon, self.beam = int(horizon), int(beam)

    def next(self, k: int, here: FloatArray, precision: FloatArray) -> FloatArray:
        plans = [(0.0, here, precision, None)]  # (score, end, precision, first step)
        for depth in range(min(self.horizon, self._left(k))):
            grown = []
            for _, end, prec, first in plans:
                try:
                    cands = self.candidates(end)
                except PlanningError:
                    if depth == 0:
                        raise
                    continue  # a dead end inside the look-ahead: drop that plan
                for b in cands:
                    p = prec + self.pred.info(end, b)
                    grown.append((self.pred.sigma_v(p), b, p, b if first is None else first))
            if not grown:
                break
            grown.sort(key=lambda g: g[0])
            plans = grown[: self.beam]
        return plans[0][3]

    def _left(self, k: int) -> int:
        return getattr(self, "steps", self.horizon) - k
