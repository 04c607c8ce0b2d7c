"""Stage ``drone_localisation``: the pose covariance Sigma^chi (4.6) from the features in view, q_pos
and the feasible set C_free (4.7) over the hall at the flight altitude and yaw (Fig. 4.5, right).

Writes ``<drone_dir>/<scene>/free_space.npz`` (lattice, q_pos, Sigma^chi, tau, box, no-fly rectangles) and
``<metrics_dir>/drone_localisation_<scene>.json``.  Refuses features that leave no feasible start, and a
start outside C_free, before anything is written.
"""

from __future__ import annotations

from typing import Any

from ddtp.cli import StageContext, config_group, config_keys
from ddtp.config.schema import Config
from ddtp.drone.planning import check_start, free_space
from ddtp.drone.scene import free_space_summary, lattice, panel_features
from ddtp.drone.store import FREE_FILE, TERRAIN_FILE, free_arrays, load_npz, metrics_name, scene_dir, terrain_from
from ddtp.errors import ConfigError
from ddtp.io import write_json, write_npz
from ddtp.tracking import stage_run


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    dc, lc = cfg.drone, cfg.drone.localisation
    sdir = scene_dir(cfg.paths.drone_dir, dc.scene)
    terrain = terrain_from(load_npz(ctx.inp(sdir) / TERRAIN_FILE, "drone_terrain"))
    xs, ys = lattice(terrain, lc.lattice_m)
    with config_group("drone.features"):
        feats = panel_features(dc.features)
    fs = free_space(
        dc.camera, feats, xs, ys, lc.altitude_m, lc.yaw_rad, lc.box, lc.no_fly, lc.tau, dc.flight.min_features
    )
    if fs.fraction_free() == 0.0:
        raise ConfigError(
            "drone.features",
            f"no point of the hall at z = {lc.altitude_m} m lies in C_free (q_pos > {lc.tau}, "
            f"{dc.flight.min_features} features in view, inside the box): no feasible start",
        )
    with config_keys(start_xy="drone.start_xy"):
        check_start(fs, dc.start_xy)
    metrics = free_space_summary(fs, len(feats))
    with stage_run(cfg, ctx, {"scene": dc.scene}) as log:
        write_npz(ctx.out(sdir) / FREE_FILE, **free_arrays(fs, feats))
        mpath = ctx.out(cfg.paths.metrics_dir) / metrics_name("drone_localisation", dc.scene)
        write_json(mpath, metrics)
        log.metrics({"fraction_free": metrics["fraction_free"], "q_pos_median": metrics["q_pos_percentiles"]["p50"]})
        log.artifact(mpath)
    print(
        f"scene {dc.scene}: C_free {100 * metrics['fraction_free']:.1f} % of the hall at z = {lc.altitude_m} m; "
        f"q_pos median {metrics['q_pos_percentiles']['p50']:.1f} 1/m"
    )
    return metrics
