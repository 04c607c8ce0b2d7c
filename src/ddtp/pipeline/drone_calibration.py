"""Stage ``drone_calibration``: how well sigma^V is calibrated over many terrains, not one (a scene's seeds
all fly over one terrain, so they test the error of what no return saw once).

Draws ``drone.calibration.halls`` random warehouse layouts (``drone.calibration.piles``) in the sand scene's
hall (run with ``drone/scene=sand``; its C_free from ``free_space.npz``), flies each once with every planner of
``drone.calibration.planners`` on the scenes' budget (:func:`ddtp.drone.campaign.fly_halls`) and scores both
estimators' z = (mu^V - V) / sigma^V (:func:`ddtp.drone.evaluation.calibration_table`).  Writes
``reports/tables/volume_calibration.{md,csv}`` (template ``volume_calibration.md.j2``),
``fig_volume_calibration.png`` and ``<metrics_dir>/drone_calibration.json``.
"""

from __future__ import annotations

import json
from typing import Any

from ddtp.cli import StageContext, config_group
from ddtp.config.schema import Config
from ddtp.drone.campaign import fly_halls, random_halls
from ddtp.drone.evaluation import calibration_table, calibration_z
from ddtp.drone.store import FREE_FILE, free_from, load_npz, scene_dir
from ddtp.io import write_csv, write_text
from ddtp.plotting.chapter4 import fig_volume_calibration
from ddtp.reports import render, table_metrics
from ddtp.tracking import publish


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    dc, cc = cfg.drone, cfg.drone.calibration
    with config_group("drone.calibration.piles"):
        halls = random_halls(dc.terrain.sand, cc.piles, cc.halls, cc.seed)
    fz = load_npz(ctx.inp(scene_dir(cfg.paths.drone_dir, dc.scene)) / FREE_FILE, f"drone_localisation@{dc.scene}")
    planners = list(cc.planners)
    flights = fly_halls(dc, halls, planners, free_from(fz, dc.localisation.box), fz["features"], cfg.workers)
    table = calibration_table(flights, planners)
    tables, fig = ctx.out(cfg.paths.tables_dir), ctx.out(cfg.paths.figures_dir) / "fig_volume_calibration.png"
    write_csv(tables / "volume_calibration.csv", table["rows"])
    kw = {"profile": cfg.profile_name, "halls": cc.halls, "piles": cc.piles, "steps": dc.budget.steps}
    write_text(tables / "volume_calibration.md", render("volume_calibration.md.j2", **kw, **table))
    fig_volume_calibration(calibration_z(flights, planners), fig)
    metrics = {"halls": cc.halls, "planners": planners, "rows": table["rows"], "flights": flights}
    publish(
        cfg,
        ctx,
        json.loads(json.dumps(metrics, default=float)),
        artifacts={None: [tables / "volume_calibration.md", tables / "volume_calibration.csv"], "figures": fig},
        logged=table_metrics("volume_calibration", table["rows"], ["planner", "estimator"]),
        tags={"scene": dc.scene},
    )
    print(f"wrote {tables / 'volume_calibration.md'} over {cc.halls} halls: {table['verdict']}")
    return metrics
