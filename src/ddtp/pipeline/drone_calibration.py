"""Stage ``drone_calibration``: how well sigma^V is calibrated over many terrains, not one.

A scene's seeds all fly over one terrain, so the error of what no return saw (the domain's edge strips
beyond the swaths) is nearly the same on every seed: a scene tests that share of sigma^V once.  This stage
draws ``drone.calibration.halls`` random warehouse layouts (:func:`ddtp.drone.campaign.random_halls`,
``drone.calibration.piles``) in the sand scene's hall (its extent, grain, roughness and C_free: run with
``drone/scene=sand``), flies each once with every planner of ``drone.calibration.planners`` (the hall's
index is the flight's seed) on the scenes' budget, and scores both estimators against each hall's true
volume (:mod:`ddtp.drone.evaluation`): z = (mu^V - V) / sigma^V has a mean |z| of about 0.8 and +-2 sigma
covers V in 95 % of the flights if sigma^V is right.  Writes ``reports/tables/volume_calibration.{md,csv}``
(template ``volume_calibration.md.j2``), ``fig_volume_calibration.png`` and
``<metrics_dir>/drone_calibration.json``.
"""

from __future__ import annotations

import json
from typing import Any

from ddtp.cli import StageContext, config_group
from ddtp.config.schema import Config
from ddtp.drone.campaign import fly_halls, random_halls
from ddtp.drone.evaluation import calibration_rows, calibration_verdict, calibration_z, planner_verdict
from ddtp.drone.store import FREE_FILE, free_from, load_npz, scene_dir
from ddtp.io import write_csv, write_json, write_text
from ddtp.plotting.chapter4 import fig_volume_calibration
from ddtp.reports import markdown_table, render, table_metrics
from ddtp.tracking import stage_run


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    dc, cc = cfg.drone, cfg.drone.calibration
    with config_group("drone.calibration.piles"):
        halls = random_halls(dc.terrain.sand, cc.piles, cc.halls, cc.seed)
    fz = load_npz(ctx.inp(scene_dir(cfg.paths.drone_dir, dc.scene)) / FREE_FILE, f"drone_localisation@{dc.scene}")
    planners = list(cc.planners)
    flights = fly_halls(dc, halls, planners, free_from(fz, dc.localisation.box), fz["features"], cfg.workers)
    rows = calibration_rows(flights, planners)
    by_planner = {p: [f for f in flights if f["planner"] == p] for p in planners}  # in hall order: paired
    tables, figs = ctx.out(cfg.paths.tables_dir), ctx.out(cfg.paths.figures_dir)
    write_csv(tables / "volume_calibration.csv", rows)
    text = render(
        "volume_calibration.md.j2",
        profile=cfg.profile_name,
        halls=cc.halls,
        piles=cc.piles,
        volumes=[f["true_volume_m3"] for f in flights],
        steps=dc.budget.steps,
        rows=rows,
        verdict=calibration_verdict(rows),
        planner_verdict=planner_verdict(by_planner, paired=True),
    )
    write_text(tables / "volume_calibration.md", text)
    fig = figs / "fig_volume_calibration.png"
    fig_volume_calibration(calibration_z(flights, planners), fig)
    metrics = {"halls": cc.halls, "planners": planners, "rows": rows, "flights": flights}
    with stage_run(cfg, ctx, {"scene": dc.scene}) as log:
        mpath = ctx.out(cfg.paths.metrics_dir) / "drone_calibration.json"
        write_json(mpath, json.loads(json.dumps(metrics, default=float)))
        log.metrics(table_metrics("volume_calibration", rows, ["planner", "estimator"]))
        for name in ("volume_calibration.md", "volume_calibration.csv"):
            log.artifact(tables / name)
        log.artifact(fig, "figures")
        log.artifact(mpath)
    print(markdown_table(rows, list(rows[0]), digits=2))
    print(calibration_verdict(rows))
    return metrics
