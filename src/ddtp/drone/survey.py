"""An independent survey of the scene, standing in for the thesis's camera-based structure-from-motion
reconstruction (Sec. 4.7, Fig. 4.11) against which the LiDAR surfaces are compared (Fig. 4.12).

The thesis had no ground truth in the warehouse, only a second measurement with its own errors.  This
module draws one from the true terrain with an error model of a photogrammetric survey scaled by
ground control points:

    p_j = c + (1 + eps_s) (x_j - c) + (0, 0, n_j),    x_j = (u_j, v_j, h(u_j, v_j)),

- x_j on the true surface h at the nodes of a grid of spacing ``spacing_m``, each jittered uniformly
  within its cell (dense points, not the terrain's own grid);
- eps_s ~ N(0, ``scale_sigma``^2): one scale error for the whole reconstruction, about the centre
  c = (x_c, y_c, 0) of the scene's floor (so heights scale by 1 + eps_s as well);
- n_j ~ N(0, ``height_sigma_m``^2): each point's own height noise.

:func:`height_differences` is Fig. 4.12's comparison: a grid-based surface interpolated (bilinearly,
"interpolation is used to obtain points from the grid-based surface model") at the survey's points in a
band of y, minus the survey's heights (:func:`survey_differences`: a flight's map's cells);
:func:`survey_surfaces` is Fig. 4.11's, the survey and the truth on the map's cells.  Nothing here is
used by the estimators.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ddtp.bounds import bounded
from ddtp.drone.terrain import Terrain
from ddtp.errors import ArgumentError

FloatArray = NDArray[np.float64]


@dataclass
class SurveySettings:
    """The independent survey's error model and Fig. 4.12's band; the schema of ``drone.survey``."""

    spacing_m: float = bounded(0.2, gt=0.0)  # one point per cell of this size (SfM clouds are dense)
    height_sigma_m: float = bounded(0.05, ge=0.0)  # each point's height noise
    scale_sigma: float = bounded(0.005, ge=0.0, lt=0.5)  # the reconstruction's scale error (relative)
    seed: int = 0
    compare_y_m: tuple[float, float] = bounded((10.0, 30.0), increasing=True)  # Fig. 4.12: 10 <= y <= 30 m


def survey(terrain: Terrain, settings: SurveySettings, stream: int = 0) -> tuple[FloatArray, float]:
    """The survey's points (M, 3) over the terrain's domain and the scale error eps_s it drew; ``stream``
    (with ``settings.seed``) picks the draw, so that two scenes' surveys are independent."""
    s = settings
    x0, x1, y0, y1 = terrain.extent_m
    nx, ny = int((x1 - x0) // s.spacing_m), int((y1 - y0) // s.spacing_m)
    if nx < 1 or ny < 1:
        raise ArgumentError("spacing_m", f"{s.spacing_m} m leaves no point on a {x1 - x0:g} x {y1 - y0:g} m domain")
    rng = np.random.default_rng([s.seed, stream])
    eps = float(rng.normal(0.0, s.scale_sigma))
    jj, ii = np.meshgrid(np.arange(nx), np.arange(ny))
    u = x0 + (jj.ravel() + rng.random(jj.size)) * (x1 - x0) / nx
    v = y0 + (ii.ravel() + rng.random(ii.size)) * (y1 - y0) / ny
    h = terrain.height_at(u, v)
    xc, yc = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
    pts = np.column_stack([xc + (1 + eps) * (u - xc), yc + (1 + eps) * (v - yc), (1 + eps) * h])
    pts[:, 2] += rng.normal(0.0, s.height_sigma_m, len(pts))
    return pts, eps


def gridded(points: FloatArray, x_edges: FloatArray, y_edges: FloatArray) -> FloatArray:
    """The points' mean height per cell of the grid with these edges (ny, nx); NaN where a cell has none."""
    n, _, _ = np.histogram2d(points[:, 1], points[:, 0], bins=[y_edges, x_edges])
    z, _, _ = np.histogram2d(points[:, 1], points[:, 0], bins=[y_edges, x_edges], weights=points[:, 2])
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(n > 0, z / np.maximum(n, 1), np.nan)


def height_differences(
    gx: FloatArray, gy: FloatArray, surface: FloatArray, points: FloatArray, y_range: tuple[float, float]
) -> FloatArray:
    """Fig. 4.12: surface(x_j, y_j) - z_j at the survey points with y in ``y_range`` that lie inside the
    grid of cell centres (gx, gy); ``surface`` is (len(gy), len(gx)), interpolated bilinearly."""
    surface = np.asarray(surface, dtype=float)
    if surface.shape != (len(gy), len(gx)):
        raise ArgumentError("surface", f"shape {surface.shape} is not (len(gy), len(gx)) = ({len(gy)}, {len(gx)})")
    lo, hi = y_range
    inside = (
        (points[:, 1] >= max(lo, gy[0]))
        & (points[:, 1] <= min(hi, gy[-1]))
        & (points[:, 0] >= gx[0])
        & (points[:, 0] <= gx[-1])
    )
    p = points[inside]
    from scipy.interpolate import RegularGridInterpolator  # here: ddtp.config imports this module, every stage

    f = RegularGridInterpolator((gy, gx), surface, method="linear")
    return f(np.column_stack([p[:, 1], p[:, 0]])) - p[:, 2]


def cell_centres(
    extent_m: tuple[float, float, float, float], shape: tuple[int, int]
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """The edges (x, y) and centres (x, y) of the map's cells: ``shape`` (ny, nx) cells over ``extent_m``."""
    x0, x1, y0, y1 = extent_m
    ny, nx = shape
    ex, ey = np.linspace(x0, x1, nx + 1), np.linspace(y0, y1, ny + 1)
    return ex, ey, 0.5 * (ex[1:] + ex[:-1]), 0.5 * (ey[1:] + ey[:-1])


def survey_differences(
    extent_m: tuple[float, float, float, float],
    final_maps: Mapping[str, FloatArray],
    points: FloatArray,
    y_band: tuple[float, float],
) -> dict[str, FloatArray]:
    """Fig. 4.12: each planner's final GP surface (``final_maps``: planner -> heights (ny, nx) m over
    ``extent_m``) interpolated at the survey's ``points`` (N, 3) with y in ``y_band``, minus their heights."""
    out = {}
    for p, mean in final_maps.items():
        _, _, gx, gy = cell_centres(extent_m, mean.shape)
        out[p] = height_differences(gx, gy, mean, points, y_band)
    return out


def survey_surfaces(
    terrain: Terrain, shape: tuple[int, int], points: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Fig. 4.11: the map's cell edges (x, y), the survey's mean height per cell, and the true terrain's
    (the mean of its nodes in each cell) on the same cells."""
    ex, ey, _, _ = cell_centres(terrain.extent_m, shape)
    tx, ty = np.meshgrid(terrain.x_m, terrain.y_m)
    truth = gridded(np.column_stack([tx.ravel(), ty.ravel(), terrain.heights_m.ravel()]), ex, ey)
    return ex, ey, gridded(points, ex, ey), truth
