"""Stage ``drone_terrain``: the pile in the hall (Sec. 4.2, 4.6), its true volume (4.1) and the slope
distribution with its fitted sigma_t (Fig. 4.4).

``drone.terrain.source``: ``dem`` (matplotlib's Jacksboro fault DEM scaled by ``scale``, as the
thesis scaled its Alps segment by 1e-3), ``file`` (any height grid with its spacing), ``cone`` (a
cone at the angle of repose, whose volume is known in closed form) or ``sand`` (a warehouse's piles,
cones and ridges at the angle of repose, ``drone.terrain.sand``); the scene (``drone.scene``) picks it
(:func:`ddtp.drone.scene.build_terrain`).  Draws the scene's independent survey (:mod:`ddtp.drone.survey`,
``drone.survey``), the stand-in for the thesis's SfM reconstruction.  Writes ``<drone_dir>/<scene>/terrain.npz``
and ``survey.npz``, Fig. 4.4 (``fig_4_4_slopes_<scene>.png``) and ``<metrics_dir>/drone_terrain_<scene>.json``.
"""

from __future__ import annotations

import zlib
from typing import Any

from ddtp.cli import StageContext, config_group
from ddtp.config.schema import Config
from ddtp.drone.scene import build_terrain, terrain_summary
from ddtp.drone.store import SURVEY_FILE, TERRAIN_FILE, metrics_name, scene_dir, terrain_arrays
from ddtp.drone.survey import survey
from ddtp.errors import ConfigError
from ddtp.io import write_json, write_npz
from ddtp.plotting.chapter4 import fig_slopes
from ddtp.tracking import stage_run


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    dc = cfg.drone
    with config_group("drone.terrain"):
        terrain, exact = build_terrain(dc.terrain, ctx.root)
    x0, x1, y0, y1 = terrain.extent_m
    b = dc.localisation.box
    if not terrain.covers(tuple(b.x), tuple(b.y)):
        raise ConfigError(
            "drone.localisation.box",
            f"the flight box x [{b.x[0]:g}, {b.x[1]:g}] m, y [{b.y[0]:g}, {b.y[1]:g}] m leaves the terrain's domain "
            f"x [{x0:g}, {x1:g}] m, y [{y0:g}, {y1:g}] m ({terrain.shape[1]} x {terrain.shape[0]} cells, "
            f"drone.terrain.source {dc.terrain.source}): give a height grid that spans the hall, or a box inside it",
        )
    with config_group("drone.survey"):
        points, scale_error = survey(terrain, dc.survey, zlib.crc32(dc.scene.encode()))  # one draw per scene
    metrics = {"scene": dc.scene, "source": dc.terrain.source, **terrain_summary(terrain, exact, points, scale_error)}
    volume, sigma_t = metrics["volume_m3"], metrics["sigma_t"]
    out = ctx.out(scene_dir(cfg.paths.drone_dir, dc.scene))
    with stage_run(cfg, ctx, {"scene": dc.scene}) as log:
        write_npz(out / SURVEY_FILE, points=points, scale_error=scale_error)
        write_npz(out / TERRAIN_FILE, **terrain_arrays(terrain, volume, sigma_t))
        fig = ctx.out(cfg.paths.figures_dir) / f"fig_4_4_slopes_{dc.scene}.png"
        fig_slopes(terrain.slopes(), sigma_t, fig)
        log.artifact(fig, "figures")
        mpath = ctx.out(cfg.paths.metrics_dir) / metrics_name("drone_terrain", dc.scene)
        write_json(mpath, metrics)
        log.metrics({"volume_m3": volume, "sigma_t": sigma_t, "survey_rms_error_m": metrics["survey_rms_error_m"]})
        log.artifact(mpath)
    print(
        f"scene {dc.scene}, terrain {dc.terrain.source}: {terrain.shape[1]} x {terrain.shape[0]} cells over {x1 - x0:.1f} x {y1 - y0:.1f} m, "
        f"V = {volume:.2f} m^3, sigma_t = {sigma_t:.3f}"
        + (f" (exact cone {exact:.2f} m^3)" if exact else "")
        + f"; survey: {len(points)} points, scale error {scale_error:+.4f}, rms {metrics['survey_rms_error_m']:.3f} m"
    )
    return metrics
