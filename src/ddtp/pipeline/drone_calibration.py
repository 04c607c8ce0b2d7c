"""Stage ``drone_calibration``: how well sigma^V is calibrated over many terrains, not one.

A scene's seeds all fly over one terrain, so the error of what no return saw (the domain's edge strips
beyond the swaths) is nearly the same on every seed: a scene tests that share of sigma^V once.  This stage
draws ``drone.calibration.halls`` random warehouse layouts (:func:`ddtp.drone.terrain.random_piles`,
``drone.calibration.piles``) in the sand scene's hall (its extent, grain, roughness and C_free: run with
``drone/scene=sand``), flies each once with every planner of ``drone.calibration.planners`` (the hall's
index is the flight's seed) on the scenes' budget, and scores both estimators against each hall's true
volume: z = (mu^V - V) / sigma^V has a mean |z| of about 0.8 and +-2 sigma covers V in 95 % of the
flights if sigma^V is right.  Writes ``reports/tables/volume_calibration.{md,csv}``,
``fig_volume_calibration.png`` and ``<metrics_dir>/drone_calibration.json``.
"""

from __future__ import annotations

import json
from dataclasses import replace
from typing import Any

import numpy as np
import pandas as pd

from ddtp.cli import StageContext, config_group
from ddtp.config.schema import Config, DroneConfig
from ddtp.drone.mission import score
from ddtp.drone.planning import FreeSpace
from ddtp.drone.terrain import SandHall, random_piles
from ddtp.io import atomic_path, write_json, write_text
from ddtp.parallel import call, process_map
from ddtp.pipeline.drone_common import FREE_FILE, free_from, load_npz, planner_verdict, scene_dir
from ddtp.pipeline.drone_flight import one_flight
from ddtp.plotting.chapter4 import fig_volume_calibration
from ddtp.reports import fmt, markdown_table, table_metrics
from ddtp.tracking import stage_run

ESTIMATORS = {"thesis": "", "calibrated": "cal_"}


def hall_flight(
    dc: DroneConfig, planner: str, hall: SandHall, free: FreeSpace, feats: np.ndarray, seed: int
) -> dict[str, Any]:
    """One planner's flight over one random hall, scored against its true volume."""
    terrain = hall.terrain()
    sigma_t, v_true = terrain.slope_sigma(), terrain.volume_m3()
    gp = dc.map.gp(dc.map.grid(terrain.extent_m, sigma_t))
    r = one_flight(dc, planner, terrain, free, gp, sigma_t, feats, seed, ())
    return {
        "planner": planner,
        "seed": seed,
        "true_volume_m3": v_true,
        "sigma_t": sigma_t,
        **score(r, v_true),
        **r.checks,
    }


def summary_rows(flights: list[dict[str, Any]], planners: list[str]) -> list[dict[str, Any]]:
    """Per planner and estimator: the error, sigma^V / mu^V, |z| and the +-2 sigma coverage over the halls."""
    rows = []
    for p in planners:
        fs = [f for f in flights if f["planner"] == p]
        for est, pre in ESTIMATORS.items():
            err = np.array([f[f"{pre}rel_error_pct"] for f in fs])
            z = np.array([(f[f"{pre}volume_m3"] - f["true_volume_m3"]) / f[f"{pre}sigma_v_m3"] for f in fs])
            rows.append(
                {
                    "planner": p.replace("_", " "),
                    "estimator": est,
                    "halls": len(fs),
                    "abs_rel_error_pct": fmt(float(np.abs(err).mean()), 2),
                    "rel_error_pct": f"{err.mean():+.2f} ± {err.std():.2f}",
                    "sigma_over_mu_pct": fmt(float(np.mean([f[f"{pre}sigma_over_mu_pct"] for f in fs])), 3),
                    "mean_abs_z": fmt(float(np.abs(z).mean()), 2),
                    "sd_z": fmt(float(z.std()), 2),
                    "coverage_2sigma": f"{int(np.sum(np.abs(z) <= 2))}/{len(fs)}",
                }
            )
    return rows


def verdict(rows: list[dict[str, Any]]) -> str:
    """The issue's test of the calibrated sigma^V, per planner, from the table's numbers."""
    ok, miss = [], []
    by = {(r["planner"], r["estimator"]): r for r in rows}
    for p in dict.fromkeys(r["planner"] for r in rows):
        c, t = by[(p, "calibrated")], by[(p, "thesis")]
        k, n = map(int, c["coverage_2sigma"].split("/"))
        good = (
            0.5 <= float(c["mean_abs_z"]) <= 1.3
            and k >= 0.9 * n
            and float(c["abs_rel_error_pct"]) <= float(t["abs_rel_error_pct"])
        )
        (ok if good else miss).append(p)
    return (
        f"**Calibrated as asked** (mean |z| in 0.5–1.3, ±2σ^V coverage ≥ 90 %, |error| no worse than the thesis "
        f"estimator's) over the random halls for: {', '.join(ok) if ok else 'none'}"
        + (f"; not for: {', '.join(miss)}." if miss else ".")
    )


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    dc, cc = cfg.drone, cfg.drone.calibration
    rng = np.random.default_rng(cc.seed)
    hall = dc.terrain.sand
    with config_group("drone.calibration.piles"):
        halls = [
            replace(hall, piles=random_piles(cc.piles, tuple(hall.extent_m), rng), seed=cc.seed + k)  # type: ignore[arg-type]
            for k in range(cc.halls)
        ]
    fz = load_npz(ctx.inp(scene_dir(cfg.paths.drone_dir, dc.scene)) / FREE_FILE, f"drone_localisation@{dc.scene}")
    free = free_from(fz, dc)
    tasks = [(hall_flight, (dc, p, h, free, fz["features"], k)) for k, h in enumerate(halls) for p in cc.planners]
    flights: list[dict[str, Any]] = process_map(call, tasks, cfg.workers)
    for f, (_, (_, _, h, _, _, k)) in zip(flights, tasks):
        f["hall"], f["piles"] = k, len(h.piles)
    rows = summary_rows(flights, list(cc.planners))
    cols = list(rows[0])
    tables, figs = ctx.out(cfg.paths.tables_dir), ctx.out(cfg.paths.figures_dir)
    with atomic_path(tables / "volume_calibration.csv") as tmp:
        pd.DataFrame(rows).to_csv(tmp, index=False)
    vols = [f["true_volume_m3"] for f in flights]
    lines = [
        "# Chapter 4: σ^V over random halls (beyond the thesis)",
        "",
        f"Measured by the `drone_calibration` stage, profile `{cfg.profile_name}`. A scene's seeds fly over one terrain, so",
        "the error of what no return saw (the domain's edge strips beyond the swaths) is nearly the same on every seed:",
        f"the volume table tests that share of σ^V once per scene. Here {cc.halls} random warehouse layouts",
        f"(`ddtp.drone.terrain.random_piles`: {cc.piles.count[0]}–{cc.piles.count[1]} cones and ridges at the angle of repose, "
        f"{cc.piles.height_m[0]:g}–{cc.piles.height_m[1]:g} m high; true volumes {min(vols):.0f}–{max(vols):.0f} m³) in the sand "
        f"scene's hall are each flown once by every planner on the scenes' budget ({dc.budget.steps} steps), the hall's index "
        "the flight's seed.",
        "",
        "- **z** = (μ^V − V) / σ^V per flight: **mean_abs_z** about 0.8 and **sd_z** about 1 if σ^V is right;",
        "  **coverage_2sigma**: flights whose V lies within μ^V ± 2σ^V (95 % if right).",
        "",
        markdown_table(rows, cols, digits=2),
        "",
        verdict(rows),
        "",
        planner_verdict({p: [f for f in flights if f["planner"] == p] for p in cc.planners}, paired=True),  # hall order
        "",
    ]
    write_text(tables / "volume_calibration.md", "\n".join(lines))
    fig = figs / "fig_volume_calibration.png"
    fig_volume_calibration(
        {
            est: {
                p: np.array(
                    [
                        (f[f"{pre}volume_m3"] - f["true_volume_m3"]) / f[f"{pre}sigma_v_m3"]
                        for f in flights
                        if f["planner"] == p
                    ]
                )
                for p in cc.planners
            }
            for est, pre in ESTIMATORS.items()
        },
        fig,
    )
    metrics = {"halls": cc.halls, "planners": list(cc.planners), "rows": rows, "flights": flights}
    with stage_run(cfg, ctx, {"scene": dc.scene}) as log:
        mpath = ctx.out(cfg.paths.metrics_dir) / "drone_calibration.json"
        write_json(mpath, json.loads(json.dumps(metrics, default=float)))
        log.metrics(table_metrics("volume_calibration", rows, ["planner", "estimator"]))
        log.artifact(tables / "volume_calibration.md")
        log.artifact(tables / "volume_calibration.csv")
        log.artifact(fig, "figures")
        log.artifact(mpath)
    print(markdown_table(rows, cols, digits=2))
    print(verdict(rows))
    return metrics
