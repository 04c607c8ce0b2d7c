"""Stage ``drone_terrain``: the pile in the hall (Sec. 4.2, 4.6), its true volume (4.1), the slope
distribution with its fitted sigma_t (Fig. 4.4) and the scene's independent survey, the stand-in for the
thesis's SfM reconstruction (:func:`ddtp.drone.scene.scene_terrain`; ``drone.terrain.source``, set by the
scene ``drone.scene``: ``dem``, ``file``, ``cone`` or ``sand``).  Writes ``<drone_dir>/<scene>/terrain.npz``
and ``survey.npz``, Fig. 4.4 (``fig_4_4_slopes_<scene>.png``) and ``<metrics_dir>/drone_terrain_<scene>.json``.
"""

from __future__ import annotations

from typing import Any

from ddtp.cli import StageContext, config_group
from ddtp.config.schema import Config
from ddtp.drone.scene import scene_terrain, terrain_summary
from ddtp.drone.store import SURVEY_FILE, TERRAIN_FILE, metrics_stem, scene_dir, terrain_arrays
from ddtp.io import write_npz
from ddtp.plotting.chapter4 import fig_slopes
from ddtp.tracking import publish


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    dc = cfg.drone
    with config_group("drone"):
        terrain, exact, points, scale_error = scene_terrain(dc, ctx.root)
    metrics = {"scene": dc.scene, "source": dc.terrain.source, **terrain_summary(terrain, exact, points, scale_error)}
    out = ctx.out(scene_dir(cfg.paths.drone_dir, dc.scene))
    write_npz(out / SURVEY_FILE, points=points, scale_error=scale_error)
    write_npz(out / TERRAIN_FILE, **terrain_arrays(terrain, metrics["volume_m3"], metrics["sigma_t"]))
    fig = ctx.out(cfg.paths.figures_dir) / f"fig_4_4_slopes_{dc.scene}.png"
    fig_slopes(terrain.slopes(), metrics["sigma_t"], fig)
    logged = {k: metrics[k] for k in ("volume_m3", "sigma_t", "survey_rms_error_m")}
    name = metrics_stem("drone_terrain", dc.scene)
    publish(cfg, ctx, metrics, name=name, artifacts={"figures": fig}, logged=logged, tags={"scene": dc.scene})
    print(f"wrote {out / TERRAIN_FILE}: V = {metrics['volume_m3']:.2f} m^3, sigma_t = {metrics['sigma_t']:.3f}")
    return metrics
