"""Stage ``drone_localisation``: the pose covariance Sigma^chi (4.6) from the features in view, q_pos
and the feasible set C_free (4.7) over the hall at the flight altitude and yaw (Fig. 4.5, right;
:func:`ddtp.drone.scene.scene_free_space`), from ``<drone_dir>/<scene>/terrain.npz``.

Writes ``<drone_dir>/<scene>/free_space.npz`` (lattice, q_pos, Sigma^chi, tau, box, no-fly rectangles) and
``<metrics_dir>/drone_localisation_<scene>.json``.  Refuses features that leave no feasible start, and a
start outside C_free, before anything is written.
"""

from __future__ import annotations

from typing import Any

from ddtp.cli import StageContext, config_group
from ddtp.config.schema import Config
from ddtp.drone.scene import free_space_summary, scene_free_space
from ddtp.drone.store import FREE_FILE, TERRAIN_FILE, free_arrays, load_npz, metrics_stem, scene_dir, terrain_from
from ddtp.io import write_npz
from ddtp.tracking import publish


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    dc = cfg.drone
    sdir = scene_dir(cfg.paths.drone_dir, dc.scene)
    terrain = terrain_from(load_npz(ctx.inp(sdir) / TERRAIN_FILE, "drone_terrain"))
    with config_group("drone"):
        fs, feats = scene_free_space(dc, terrain)
    metrics = free_space_summary(fs, len(feats))
    write_npz(ctx.out(sdir) / FREE_FILE, **free_arrays(fs, feats))
    q50 = metrics["q_pos_percentiles"]["p50"]
    logged = {"fraction_free": metrics["fraction_free"], "q_pos_median": q50}
    name = metrics_stem("drone_localisation", dc.scene)
    publish(cfg, ctx, metrics, name=name, logged=logged, tags={"scene": dc.scene})
    print(f"wrote {sdir}/{FREE_FILE}: C_free {100 * metrics['fraction_free']:.1f} %, q_pos median {q50:.1f} 1/m")
    return metrics
