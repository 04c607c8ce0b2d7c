"""Stage ``drone_localisation``: the pose covariance Sigma^chi (4.6) from the features in view, q_pos
and the feasible set C_free (4.7) over the hall at the flight altitude and yaw (Fig. 4.5, right).

Writes ``<drone_dir>/<scene>/free_space.npz`` (lattice, q_pos, Sigma^chi, tau, box, no-fly rectangles) and
``<metrics_dir>/drone_localisation_<scene>.json``.  Refuses features that leave no feasible start, and a
start outside C_free, before anything is written.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ddtp.cli import StageContext
from ddtp.config.schema import Config
from ddtp.drone.planning import free_space
from ddtp.errors import ConfigError
from ddtp.io import write_json, write_npz
from ddtp.pipeline.drone_common import (
    FREE_FILE,
    TERRAIN_FILE,
    features,
    load_npz,
    metrics_name,
    scene_dir,
    terrain_from,
)
from ddtp.tracking import stage_run


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    dc, lc = cfg.drone, cfg.drone.localisation
    sdir = scene_dir(cfg.paths.drone_dir, dc.scene)
    terrain = terrain_from(load_npz(ctx.inp(sdir) / TERRAIN_FILE, "drone_terrain"))
    x0, x1, y0, y1 = terrain.extent_m
    xs = np.arange(x0, x1 + 1e-9, lc.lattice_m)
    ys = np.arange(y0, y1 + 1e-9, lc.lattice_m)
    feats = features(dc)
    fs = free_space(
        dc.camera, feats, xs, ys, lc.altitude_m, lc.yaw_rad, lc.box, lc.no_fly, lc.tau, dc.flight.min_features
    )
    frac = fs.fraction_free()
    if frac == 0.0:
        raise ConfigError(
            "drone.features",
            f"no point of the hall at z = {lc.altitude_m} m lies in C_free (q_pos > {lc.tau}, "
            f"{dc.flight.min_features} features in view, inside the box): no feasible start",
        )
    if not fs.free(np.asarray(dc.start_xy, dtype=float))[0]:
        raise ConfigError("drone.start_xy", f"start ({dc.start_xy[0]:.2f}, {dc.start_xy[1]:.2f}) m lies outside C_free")
    q = fs.q[fs.q > 0]
    metrics = {
        "lattice": [len(xs), len(ys)],
        "features": len(feats),
        "fraction_free": frac,
        "tau": lc.tau,
        "q_pos_percentiles": {
            "p5": float(np.percentile(q, 5)),
            "p50": float(np.median(q)),
            "p95": float(np.percentile(q, 95)),
        },
        "unobservable_fraction": float(np.mean(fs.q == 0)),
    }
    with stage_run(cfg, ctx, {"scene": dc.scene}) as log:
        write_npz(
            ctx.out(sdir) / FREE_FILE,
            xs=fs.xs,
            ys=fs.ys,
            q=fs.q,
            sigma=fs.sigma,
            tau=fs.tau,
            no_fly=np.asarray(fs.no_fly, dtype=float).reshape(-1, 4),
            z=fs.z,
            yaw=fs.yaw,
            features=feats,
        )
        mpath = ctx.out(cfg.paths.metrics_dir) / metrics_name("drone_localisation", dc.scene)
        write_json(mpath, metrics)
        log.metrics({"fraction_free": frac, "q_pos_median": metrics["q_pos_percentiles"]["p50"]})
        log.artifact(mpath)
    print(
        f"scene {dc.scene}: C_free {100 * frac:.1f} % of the hall at z = {lc.altitude_m} m; q_pos median {np.median(q):.1f} 1/m"
    )
    return metrics
