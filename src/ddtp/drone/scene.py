"""A scene (Sec. 4.2, 4.6): the pile in the hall as its terrain settings build it, the features on the
hall's wall, and what the terrain and C_free stages report of them.

``terrain.source`` picks the builder: ``dem`` (matplotlib's Jacksboro fault DEM scaled by ``scale``, as
the thesis scaled its Alps segment by 1e-3), ``file`` (any height grid with its spacing), ``cone`` (a cone at
the angle of repose, whose volume is known in closed form) or ``sand`` (a warehouse's piles,
:class:`~ddtp.drone.terrain.SandHall`).  Errors name the argument (``file``, ``sand.<its argument>``,
``panels``); the stage maps them to the config key.  :func:`scene_terrain` and :func:`scene_free_space`
take the drone's whole settings group and name an argument by its path in it (``terrain.file``,
``localisation.box``, ``features.panels``).
"""

from __future__ import annotations

import zlib
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ddtp.drone.planning import FreeSpace, check_start, free_space
from ddtp.drone.survey import survey
from ddtp.drone.terrain import Terrain, cone, from_dem, from_file
from ddtp.errors import ArgumentError

if TYPE_CHECKING:
    from ddtp.config.schema import DroneConfig, DroneFeaturesConfig, DroneTerrainConfig

FloatArray = NDArray[np.float64]


def build_terrain(tc: DroneTerrainConfig, root: Path) -> tuple[Terrain, float | None]:
    """The hall's terrain and, for the cone, its exact volume pi r^2 h / 3 (else None).  A ``file`` path
    that is not absolute is taken from ``root``; ``vertical_scale`` multiplies the DEM's and a file's heights."""
    if tc.source == "dem":
        t = from_dem(scale=tc.scale)
        return replace(t, heights_m=t.heights_m * tc.vertical_scale), None
    if tc.source == "sand":
        try:
            return tc.sand.terrain(), None
        except ArgumentError as exc:
            raise ArgumentError(f"sand.{exc.argument}", exc.message) from exc
    if tc.source == "file":
        if not tc.file:
            raise ArgumentError("file", "source 'file' needs a height grid file")
        p = Path(tc.file)
        t = from_file(p if p.is_absolute() else root / p, tc.file_spacing_m)
        return replace(t, heights_m=t.heights_m * tc.vertical_scale), None
    t, exact = cone(tc.cone.radius_m, tc.cone.repose_deg, tc.cone.spacing_m, tc.cone.margin_m)
    return Terrain(t.heights_m, t.dx_m, t.dy_m, 0.0, 0.0), exact  # the hall's corner at the origin, like the DEM's


@contextmanager
def _within(group: str) -> Iterator[None]:
    """An argument error of a call given the settings ``group`` named by its path: ``<group>.<argument>``."""
    try:
        yield
    except ArgumentError as exc:
        raise ArgumentError(f"{group}.{exc.argument}", exc.message) from exc


def scene_terrain(dc: DroneConfig, root: Path) -> tuple[Terrain, float | None, FloatArray, float]:
    """The scene's terrain and its exact volume where known (:func:`build_terrain` of ``terrain``, files from
    ``root``), and its independent survey: the points (M, 3) and the scale error drawn
    (:func:`~ddtp.drone.survey.survey` of ``survey``, one draw per scene name ``scene``).  A terrain whose
    domain does not hold the flight box is refused (``localisation.box``) before the survey is drawn."""
    with _within("terrain"):
        terrain, exact = build_terrain(dc.terrain, root)
    x0, x1, y0, y1 = terrain.extent_m
    b = dc.localisation.box
    if not terrain.covers(tuple(b.x), tuple(b.y)):
        raise ArgumentError(
            "localisation.box",
            f"the flight box x [{b.x[0]:g}, {b.x[1]:g}] m, y [{b.y[0]:g}, {b.y[1]:g}] m leaves the terrain's domain "
            f"x [{x0:g}, {x1:g}] m, y [{y0:g}, {y1:g}] m ({terrain.shape[1]} x {terrain.shape[0]} cells, "
            f"terrain.source {dc.terrain.source}): give a height grid that spans the hall, or a box inside it",
        )
    with _within("survey"):
        points, scale_error = survey(terrain, dc.survey, zlib.crc32(dc.scene.encode()))
    return terrain, exact, points, scale_error


def scene_free_space(dc: DroneConfig, terrain: Terrain) -> tuple[FreeSpace, FloatArray]:
    """C_free (4.7) over ``terrain``'s hall on the lattice of ``localisation`` (:func:`lattice`), at its
    altitude and yaw, from the wall's features (:func:`panel_features` of ``features``), and the features
    (N, 3).  Refused: no panel (``features.panels``), features that leave no point of the hall in C_free
    (``features``: no feasible start) and a start outside C_free (``start_xy``)."""
    lc = dc.localisation
    xs, ys = lattice(terrain, lc.lattice_m)
    with _within("features"):
        feats = panel_features(dc.features)
    fs = free_space(
        dc.camera, feats, xs, ys, lc.altitude_m, lc.yaw_rad, lc.box, lc.no_fly, lc.tau, dc.flight.min_features
    )
    if fs.fraction_free() == 0.0:
        raise ArgumentError(
            "features",
            f"no point of the hall at z = {lc.altitude_m} m lies in C_free (q_pos > {lc.tau}, "
            f"{dc.flight.min_features} features in view, inside the box): no feasible start",
        )
    check_start(fs, dc.start_xy)
    return fs, feats


def panel_features(fc: DroneFeaturesConfig) -> FloatArray:
    """Feature positions (N, 3) on the wall x = ``wall_x_m``, panel by panel: each an ny x nz grid over its
    y and z ranges.  No panel (``panels``) is refused: the drone could not localise anywhere."""
    pts = []
    for p in fc.panels:
        yy, zz = np.meshgrid(np.linspace(p.y[0], p.y[1], p.ny), np.linspace(p.z[0], p.z[1], p.nz))
        pts.append(np.column_stack([np.full(yy.size, fc.wall_x_m), yy.ravel(), zz.ravel()]))
    if not pts:
        raise ArgumentError("panels", "no feature panel: the drone could not localise anywhere")
    return np.concatenate(pts)


def terrain_summary(terrain: Terrain, exact_m3: float | None, points: FloatArray, scale_error: float) -> dict[str, Any]:
    """The terrain's grid, its volume V (4.1) (and the exact one where known), heights and sigma_t (4.10),
    and its survey's size, scale error and rms height error against the truth at the points' (x, y)."""
    x0, x1, y0, y1 = terrain.extent_m
    survey_err = points[:, 2] - terrain.height_at(points[:, 0], points[:, 1])
    return {
        "shape": list(terrain.shape),
        "dx_m": terrain.dx_m,
        "dy_m": terrain.dy_m,
        "extent_m": [x0, x1, y0, y1],
        "area_m2": (x1 - x0) * (y1 - y0),
        "volume_m3": terrain.volume_m3(),
        "exact_volume_m3": exact_m3,
        "max_height_m": float(terrain.heights_m.max()),
        "mean_height_m": float(terrain.heights_m.mean()),
        "sigma_t": terrain.slope_sigma(),
        "survey_points": len(points),
        "survey_scale_error": scale_error,
        "survey_rms_error_m": float(np.sqrt(np.mean(survey_err**2))),
    }


def lattice(terrain: Terrain, spacing_m: float) -> tuple[FloatArray, FloatArray]:
    """The lattice C_free is computed on: x and y every ``spacing_m`` from the terrain's corner, its far
    edges included where they fall on it."""
    x0, x1, y0, y1 = terrain.extent_m
    return np.arange(x0, x1 + 1e-9, spacing_m), np.arange(y0, y1 + 1e-9, spacing_m)


def free_space_summary(free: FreeSpace, features: int) -> dict[str, Any]:
    """C_free's lattice size, the number of features, the share of the lattice in C_free, tau, the
    5th/50th/95th percentiles of q_pos (4.7) where it is defined, and the share where it is not."""
    q = free.q[free.q > 0]
    return {
        "lattice": [len(free.xs), len(free.ys)],
        "features": features,
        "fraction_free": free.fraction_free(),
        "tau": free.tau,
        "q_pos_percentiles": {
            "p5": float(np.percentile(q, 5)),
            "p50": float(np.median(q)),
            "p95": float(np.percentile(q, 95)),
        },
        "unobservable_fraction": float(np.mean(free.q == 0)),
    }
