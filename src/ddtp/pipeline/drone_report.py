"""Stage ``drone_report``: Figs 4.1, 4.2, 4.5-4.8 (the first of ``drone.scenes``, the thesis's simulation),
4.9-4.10 (each further scene, its warehouse experiment), 4.11-4.12 (every scene: its independent survey
and the LiDAR surfaces against it) and ``reports/tables/volume.md`` (per scene and planner: relative
volume error and sigma^V / mu^V over the seeds, the +-2 sigma coverage, the budget flown) beside the
thesis's Sec. 4.6 numbers (:mod:`ddtp.drone.evaluation`, template ``volume.md.j2``)."""

from __future__ import annotations

from typing import Any

import numpy as np

from ddtp.cli import StageContext
from ddtp.config.schema import Config
from ddtp.drone import evaluation as ev
from ddtp.drone.store import (
    FREE_FILE,
    PLANNERS,
    SURVEY_FILE,
    TERRAIN_FILE,
    final_map,
    flight_file,
    free_from,
    load_npz,
    scene_dir,
    summary,
    terrain_from,
)
from ddtp.drone.survey import survey_differences
from ddtp.io import write_csv, write_json, write_text
from ddtp.plotting.chapter4 import scene_figures, simulation_figures
from ddtp.reports import load_thesis_results, markdown_table, render, table_metrics
from ddtp.tracking import stage_run


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    dc = cfg.drone
    thesis = load_thesis_results(ctx.inp(cfg.paths.thesis_results))["chapter_4_headlines"]
    figs, band = ctx.out(cfg.paths.figures_dir), tuple(dc.survey.compare_y_m)
    rows, flight_rows, sigmas, sums_all, scenes, verdicts = [], [], {}, {}, [], []
    for index, scene in enumerate(dc.scenes):
        sdir = ctx.inp(scene_dir(cfg.paths.drone_dir, scene))
        tz = load_npz(sdir / TERRAIN_FILE, f"drone_terrain@{scene}")
        flights = {p: load_npz(sdir / flight_file(p), f"drone_flight@{scene}-{p}") for p in PLANNERS}
        fz = load_npz(sdir / FREE_FILE, f"drone_localisation@{scene}")
        sz = load_npz(sdir / SURVEY_FILE, f"drone_terrain@{scene}")
        terrain, v_true = terrain_from(tz), float(tz["volume_m3"])
        sums_all[scene] = sums = {p: summary(a) for p, a in flights.items()}
        seeds = {p: s["seeds"][0] for p, s in sums.items()}
        finals = {p: m for p, f in flights.items() if (m := final_map(f)) is not None}
        diffs = survey_differences(terrain.extent_m, finals, sz["points"], band)  # type: ignore[arg-type]
        if index == 0:
            free = free_from(fz, dc.localisation.box)
            start = np.array([*dc.start_xy, dc.localisation.altitude_m])
            view = ev.start_view(dc.camera, fz["features"], start, free.yaw, dc.flight.min_features)
            px = (dc.camera.width_px, dc.camera.height_px)
            simulation_figures(
                figs, terrain, fz["features"], start, view, px, free, ev.free_map(free), flights, seeds, v_true
            )
        scene_figures(figs, index, scene, terrain, flights, seeds, sz["points"], band, diffs)  # type: ignore[arg-type]
        r, f, s = ev.scene_rows(scene, terrain.extent_m, sums, finals, diffs, thesis if index == 0 else {})
        rows, flight_rows, sigmas = rows + r, flight_rows + f, sigmas | s
        scenes.append(ev.scene_facts(scene, terrain, tz, sums["square_wave"], sz))
        verdicts.append({"scene": scene, "text": ev.planner_verdict({p: sums[p]["per_seed"] for p in PLANNERS})})
    tables = ctx.out(cfg.paths.tables_dir)
    write_csv(tables / "volume.csv", rows)
    write_csv(tables / "volume_flights.csv", flight_rows)
    note = ev.calibration_note(sigmas)
    kw = {"scenes": scenes, "rows": rows, "flight_rows": flight_rows, "verdicts": verdicts, "note": note}
    text = render("volume.md.j2", profile=cfg.profile_name, drone=dc, thesis=thesis, **kw)
    write_text(tables / "volume.md", text)
    metrics = ev.report_metrics(sums_all)
    with stage_run(cfg, ctx) as log:
        mpath = ctx.out(cfg.paths.metrics_dir) / "drone_report.json"
        write_json(mpath, metrics)
        log.metrics(table_metrics("volume", rows, ["scene", "planner", "estimator"]))  # every cell
        log.metrics(table_metrics("volume_flights", flight_rows, ["scene", "planner"]))
        for name in ("volume.md", "volume.csv", "volume_flights.csv"):
            log.artifact(tables / name)
        for fig in sorted(figs.glob("fig_4_*.png")):
            if not fig.name.startswith("fig_4_4_slopes"):  # drone_terrain's
                log.artifact(fig, "figures")
    print(markdown_table(rows, list(rows[0]), digits=2))
    print(markdown_table(flight_rows, list(flight_rows[0]), digits=2))
    return metrics
