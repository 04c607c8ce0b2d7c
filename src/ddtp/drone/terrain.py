"""The pile in the hall (Sec. 4.2): a height grid h(x) over the domain D, its volume (4.1) and
the slope distribution whose fitted sigma_t condenses LiDAR errors into height errors (4.10).

Three sources, one type:

- :func:`from_dem`: a real elevation model scaled into the hall (the thesis scaled a segment of
  the Swiss Alps by 1e-3; matplotlib ships a real DEM, ``jacksboro_fault_dem.npz``, 344 x 403
  cells of 3 arc-seconds, read through ``matplotlib.cbook.get_sample_data``);
- :func:`from_file`: any user heightmap (``.npy``/``.npz``/``.csv`` grid with its spacing);
- :func:`cone`: a cone at the angle of repose, whose volume pi r^2 h / 3 is known in closed form;
- :func:`sand_piles`: loose material in a hall as it lies after pouring (Sec. 4.6's warehouse): piles
  poured at points or along lines (cones and ridges at the angle of repose), merged where they meet,
  their tops cut flat where a loader took from them, with a small surface roughness.

The volume (4.1) is the integral of the bilinear interpolant of the grid (trapezoidal rule in
both directions, :func:`scipy.integrate.trapezoid`); heights are above the hall floor, z = 0.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numba
import numpy as np
from numpy.typing import NDArray

from ddtp.bounds import bounded
from ddtp.errors import ArgumentError, DataError

FloatArray = NDArray[np.float64]
EARTH_M_PER_DEG = 111_320.0  # metres per degree of latitude (and of longitude at the equator)


@dataclass(frozen=True)
class Terrain:
    """Heights h[i, j] (m) at x = x0 + j dx, y = y0 + i dy; the domain D is the grid's extent."""

    heights_m: FloatArray
    dx_m: float
    dy_m: float
    x0_m: float = 0.0
    y0_m: float = 0.0

    def __post_init__(self) -> None:
        h = np.asarray(self.heights_m, dtype=float)
        if h.ndim != 2 or min(h.shape) < 2:
            raise DataError("terrain", f"heights must be a 2-D grid of at least 2 x 2, got shape {h.shape}")
        if not np.all(np.isfinite(h)):
            i, j = np.argwhere(~np.isfinite(h))[0]
            raise DataError(
                "terrain",
                f"heights hold {int(np.sum(~np.isfinite(h)))} non-finite values (first at row {i}, column {j})",
            )
        if not (self.dx_m > 0 and self.dy_m > 0):
            raise DataError("terrain", f"grid spacing must be > 0, got dx {self.dx_m}, dy {self.dy_m}")
        object.__setattr__(self, "heights_m", np.ascontiguousarray(h))

    @property
    def shape(self) -> tuple[int, int]:
        return self.heights_m.shape  # type: ignore[return-value]

    def covers(self, x_m: tuple[float, float], y_m: tuple[float, float]) -> bool:
        """Whether D holds the rectangle x_m x y_m (a flight box's ground footprint): outside D the
        drone would map ground the height grid does not describe."""
        x0, x1, y0, y1 = self.extent_m
        return x0 <= x_m[0] and x_m[1] <= x1 and y0 <= y_m[0] and y_m[1] <= y1

    @property
    def x_m(self) -> FloatArray:
        return self.x0_m + self.dx_m * np.arange(self.shape[1])

    @property
    def y_m(self) -> FloatArray:
        return self.y0_m + self.dy_m * np.arange(self.shape[0])

    @property
    def extent_m(self) -> tuple[float, float, float, float]:
        """D = [x-, x+] x [y-, y+]."""
        return (self.x0_m, float(self.x_m[-1]), self.y0_m, float(self.y_m[-1]))

    def volume_m3(self) -> float:
        """V = iint_D h(x) dx (4.1), trapezoidal in both directions."""
        import scipy.integrate  # here: ddtp.config imports this module for its settings, every stage at start

        inner = scipy.integrate.trapezoid(self.heights_m, dx=self.dx_m, axis=1)
        return float(scipy.integrate.trapezoid(inner, dx=self.dy_m))

    def slopes(self) -> FloatArray:
        """The terrain's slopes dh/dx and dh/dy at every cell (central differences), pooled."""
        gy, gx = np.gradient(self.heights_m, self.dy_m, self.dx_m)
        return np.concatenate([gx.ravel(), gy.ravel()])

    def slope_sigma(self) -> float:
        """sigma_t: the standard deviation of N(0, sigma_t) fitted to the slope histogram (Fig. 4.4).

        The maximum-likelihood fit of a zero-mean normal is the root mean square of the slopes."""
        s = self.slopes()
        return float(np.sqrt(np.mean(s**2)))

    def height_at(self, x_m: FloatArray, y_m: FloatArray) -> FloatArray:
        """Bilinear interpolation of h at points (x, y); points outside D get the nearest edge value
        (:func:`bilinear`, compiled: the ray caster calls it some 10^7 times a flight)."""
        x, y = np.broadcast_arrays(np.asarray(x_m, dtype=float), np.asarray(y_m, dtype=float))
        out = np.empty(x.shape)
        _bilinear_many(*self.grid_args(), np.ascontiguousarray(x).ravel(), np.ascontiguousarray(y).ravel(), out.ravel())
        return out

    def grid_args(self) -> tuple[FloatArray, float, float, float, float]:
        """(heights, dx, dy, x0, y0): the grid as the compiled kernels take it."""
        return self.heights_m, float(self.dx_m), float(self.dy_m), float(self.x0_m), float(self.y0_m)


@numba.njit(cache=True)
def bilinear(heights, dx, dy, x0, y0, x, y):  # pragma: no cover - compiled
    """h at (x, y) from the grid's four nodes around it (clamped to D)."""
    ny, nx = heights.shape
    fx = min(max((x - x0) / dx, 0.0), nx - 1 - 1e-9)
    fy = min(max((y - y0) / dy, 0.0), ny - 1 - 1e-9)
    j, i = int(fx), int(fy)
    ax, ay = fx - j, fy - i
    return (heights[i, j] * (1 - ax) + heights[i, j + 1] * ax) * (1 - ay) + (
        heights[i + 1, j] * (1 - ax) + heights[i + 1, j + 1] * ax
    ) * ay


@numba.njit(cache=True)
def _bilinear_many(heights, dx, dy, x0, y0, x, y, out):  # pragma: no cover - compiled
    for k in range(x.shape[0]):
        out[k] = bilinear(heights, dx, dy, x0, y0, x[k], y[k])


def from_dem(scale: float = 1e-3, window: tuple[int, int, int, int] | None = None, floor: str = "min") -> Terrain:
    """matplotlib's Jacksboro fault DEM scaled by ``scale`` in all three directions.

    ``window`` = (row0, row1, col0, col1) takes a part of it; ``floor="min"`` puts its lowest point
    on the hall floor (z = 0)."""
    import matplotlib.cbook as cbook

    dem = cbook.get_sample_data("jacksboro_fault_dem.npz")
    z = np.asarray(dem["elevation"], dtype=float)
    lat = 0.5 * (float(dem["ymin"]) + float(dem["ymax"]))
    dx = float(dem["dx"]) * EARTH_M_PER_DEG * np.cos(np.radians(lat)) * scale
    dy = float(dem["dy"]) * EARTH_M_PER_DEG * scale
    if window is not None:
        r0, r1, c0, c1 = window
        z = z[r0:r1, c0:c1]
    z = z * scale
    if floor == "min":
        z = z - z.min()
    return Terrain(z, dx, dy)


def from_file(path: str | Path, dx_m: float, dy_m: float | None = None, key: str = "heights") -> Terrain:
    """A user heightmap: ``.npy``, ``.npz`` (array ``key``) or ``.csv`` (rows of heights, metres)."""
    p = Path(path)
    if not p.is_file():
        raise DataError(p, "missing (expected a height grid: .npy, .npz or .csv)")
    try:
        if p.suffix == ".npy":
            h = np.load(p)
        elif p.suffix == ".npz":
            with np.load(p) as npz:
                h = npz[key]
        else:
            h = np.loadtxt(p, delimiter=",")
    except Exception as exc:  # noqa: BLE001 - any unreadable file is one clear error
        raise DataError(p, f"not a readable height grid: {exc}") from exc
    try:
        return Terrain(np.asarray(h, dtype=float), dx_m, dy_m if dy_m is not None else dx_m)
    except DataError as exc:
        raise DataError(p, str(exc).split(": ", 1)[-1]) from exc


def cone(radius_m: float, repose_deg: float, spacing_m: float, margin_m: float = 0.5) -> tuple[Terrain, float]:
    """A cone of bulk material at its angle of repose, and its exact volume pi r^2 h / 3."""
    height = radius_m * np.tan(np.radians(repose_deg))
    half = radius_m + margin_m
    n = int(np.ceil(2 * half / spacing_m)) + 1
    c = np.linspace(-half, half, n)
    xx, yy = np.meshgrid(c, c)
    r = np.hypot(xx, yy)
    h = np.clip(height * (1.0 - r / radius_m), 0.0, None)
    step = c[1] - c[0]
    return Terrain(h, step, step, -half, -half), float(np.pi * radius_m**2 * height / 3.0)


@dataclass
class Pile:
    """One pile: poured along the segment ``start`` -> ``end`` (a point if they are equal) to a crest
    ``height_m`` above the floor, flattened at ``cap_m`` (``None``: not flattened)."""

    start: list[float] = field(default_factory=lambda: [0.0, 0.0])
    end: list[float] = field(default_factory=lambda: [0.0, 0.0])
    height_m: float = bounded(1.0, gt=0.0)
    cap_m: float | None = None


@dataclass
class SandHall:
    """Loose material in a hall (:func:`sand_piles`); the schema of ``drone.terrain.sand``."""

    extent_m: list[float] = field(default_factory=lambda: [0.0, 30.0, 0.0, 32.0])  # [x0, x1, y0, y1]
    spacing_m: float = bounded(0.1, gt=0.0)
    repose_deg: float = bounded(34.0, gt=0.0, lt=90.0)  # dry sand: 30-35 degrees
    roughness_m: float = bounded(0.03, ge=0.0)
    roughness_scale_m: float = bounded(0.5, gt=0.0)
    seed: int = 0
    piles: list[Pile] = field(default_factory=list)

    def terrain(self) -> Terrain:
        x0, x1, y0, y1 = self.extent_m
        return sand_piles(
            self.piles,
            (x0, x1, y0, y1),
            self.spacing_m,
            self.repose_deg,
            self.roughness_m,
            self.roughness_scale_m,
            self.seed,
        )


def sand_piles(
    piles: list[Pile],
    extent_m: tuple[float, float, float, float],
    spacing_m: float,
    repose_deg: float,
    roughness_m: float = 0.0,
    roughness_scale_m: float = 0.5,
    seed: int = 0,
) -> Terrain:
    """Heights h(x) = max(max_i min(tan(phi) (r_i - d_i(x)), cap_i), 0) + roughness: pile i is a cone
    (a point source) or a ridge (a line source) of crest height H_i and base half-width r_i = H_i / tan(phi)
    at the angle of repose phi, d_i the distance to its crest line; piles that meet merge along their
    envelope (material at repose fills up to the highest of them, no higher).  The roughness is white
    noise smoothed over ``roughness_scale_m`` (Gaussian filter) and scaled to ``roughness_m`` rms, on the
    piles only, faded in from their toes (the floor stays flat)."""
    from scipy.ndimage import gaussian_filter

    if not 0 < repose_deg < 90:
        raise ArgumentError("repose_deg", f"the angle of repose must lie in (0, 90) degrees, got {repose_deg}")
    if not piles:
        raise ArgumentError("piles", "no pile: give at least one")
    x0, x1, y0, y1 = extent_m
    nx, ny = int(round((x1 - x0) / spacing_m)) + 1, int(round((y1 - y0) / spacing_m)) + 1
    if nx < 2 or ny < 2:
        raise ArgumentError("extent_m", f"{extent_m} at {spacing_m} m spacing is not a 2-D grid")
    xs, ys = np.linspace(x0, x1, nx), np.linspace(y0, y1, ny)
    xx, yy = np.meshgrid(xs, ys)
    slope = np.tan(np.radians(repose_deg))
    h = np.zeros_like(xx)
    for k, p in enumerate(piles):
        if p.height_m <= 0 or (p.cap_m is not None and not 0 < p.cap_m <= p.height_m):
            raise ArgumentError(f"piles[{k}]", f"height {p.height_m} m and cap {p.cap_m} m: need 0 < cap <= height")
        a, b = np.asarray(p.start, dtype=float), np.asarray(p.end, dtype=float)
        ab = b - a
        t = np.clip(((xx - a[0]) * ab[0] + (yy - a[1]) * ab[1]) / max(float(ab @ ab), 1e-12), 0.0, 1.0)
        d = np.hypot(xx - (a[0] + t * ab[0]), yy - (a[1] + t * ab[1]))
        hk = slope * (p.height_m / slope - d)
        if p.cap_m is not None:
            hk = np.minimum(hk, p.cap_m)
        h = np.maximum(h, hk)
    if roughness_m > 0:
        step = xs[1] - xs[0]
        noise = gaussian_filter(np.random.default_rng(seed).normal(size=h.shape), roughness_scale_m / step)
        toe = np.clip(h / (5 * roughness_m), 0.0, 1.0)  # faded in over the piles' lowest 5 roughness heights
        h = np.clip(h + toe * roughness_m * noise / noise.std(), 0.0, None)
    return Terrain(h, xs[1] - xs[0], ys[1] - ys[0], x0, y0)


@dataclass
class RandomPiles:
    """Random warehouse layouts (:func:`random_piles`): the terrains a calibration study flies over, none of
    them a scene of the repo; the schema of ``drone.calibration.piles``."""

    count: tuple[int, int] = bounded((2, 5), increasing=True)  # piles per hall, uniform in this range
    height_m: tuple[float, float] = bounded((1.5, 4.5), increasing=True)  # crest heights
    ridge_fraction: float = bounded(0.5, ge=0.0, le=1.0)  # the share of ridges (the rest: cones)
    ridge_length_m: tuple[float, float] = bounded((3.0, 14.0), increasing=True)
    cap_fraction: float = bounded(0.3, ge=0.0, le=1.0)  # the share a loader has taken from (capped)
    margin_m: float = bounded(3.0, ge=0.0)  # crest lines this far inside the hall's walls


def random_piles(
    settings: RandomPiles, extent_m: tuple[float, float, float, float], rng: np.random.Generator
) -> list[Pile]:
    """One random layout: ``count`` piles, each a cone or a ridge of random crest line (uniform position
    and heading inside the hall less ``margin_m``), crest height and, for a share, a cap at 60-95 % of it.
    Piles may overlap (:func:`sand_piles` merges them) and their flanks may reach the walls."""
    s = settings
    x0, x1, y0, y1 = extent_m
    lo = np.array([x0 + s.margin_m, y0 + s.margin_m])
    hi = np.array([x1 - s.margin_m, y1 - s.margin_m])
    if np.any(hi <= lo):
        raise ArgumentError("margin_m", f"{s.margin_m} m from each wall leaves no room in {list(extent_m)}")
    piles = []
    for _ in range(int(rng.integers(s.count[0], s.count[1] + 1))):
        a = rng.uniform(lo, hi)
        b = a.copy()
        if rng.random() < s.ridge_fraction:
            heading = rng.uniform(0.0, np.pi)
            b = np.clip(a + rng.uniform(*s.ridge_length_m) * np.array([np.cos(heading), np.sin(heading)]), lo, hi)
        h = float(rng.uniform(*s.height_m))
        cap = float(rng.uniform(0.6, 0.95) * h) if rng.random() < s.cap_fraction else None
        piles.append(Pile(start=a.tolist(), end=b.tolist(), height_m=h, cap_m=cap))
    return piles
