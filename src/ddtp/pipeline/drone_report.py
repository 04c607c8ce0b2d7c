"""Stage ``drone_report``: Figs 4.1, 4.2, 4.5-4.8 (the first of ``drone.scenes``, the thesis's simulation),
4.9-4.10 (each further scene, its warehouse experiment), 4.11-4.12 (every scene: its independent survey
and the LiDAR surfaces against it) and ``reports/tables/volume.{md,csv}``, ``volume_flights.csv`` (per scene
and planner: both estimators over the seeds beside the thesis's Sec. 4.6 numbers, template ``volume.md.j2``),
from every scene's files (:func:`ddtp.drone.evaluation.scene_flights`)."""

from __future__ import annotations

from typing import Any

from ddtp.cli import StageContext
from ddtp.config.schema import Config
from ddtp.drone import evaluation as ev
from ddtp.drone.store import load_scene, scene_dir
from ddtp.io import write_csv, write_text
from ddtp.plotting.chapter4 import volume_figures
from ddtp.reports import load_thesis_results, render, table_metrics
from ddtp.tracking import publish


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    dc = cfg.drone
    thesis = load_thesis_results(ctx.inp(cfg.paths.thesis_results))["chapter_4_headlines"]
    band = tuple(dc.survey.compare_y_m)
    files = [load_scene(ctx.inp(scene_dir(cfg.paths.drone_dir, s)), s) for s in dc.scenes]
    scenes = [ev.scene_flights(f, dc.localisation.box, band) for f in files]
    view = ev.camera_view(dc.camera, scenes[0], dc.start_xy, dc.localisation.altitude_m, dc.flight.min_features)
    figures = volume_figures(ctx.out(cfg.paths.figures_dir), scenes, view, band)
    content = ev.volume_tables(scenes, thesis)
    tables = ctx.out(cfg.paths.tables_dir)
    write_csv(tables / "volume.csv", content["rows"])
    write_csv(tables / "volume_flights.csv", content["flight_rows"])
    write_text(
        tables / "volume.md", render("volume.md.j2", profile=cfg.profile_name, drone=dc, thesis=thesis, **content)
    )
    metrics = ev.report_metrics({s.name: s.summaries for s in scenes})
    logged = table_metrics("volume", content["rows"], ["scene", "planner", "estimator"])  # every cell
    logged |= table_metrics("volume_flights", content["flight_rows"], ["scene", "planner"])
    written = [tables / n for n in ("volume.md", "volume.csv", "volume_flights.csv")]
    publish(cfg, ctx, metrics, artifacts={None: written, "figures": figures}, logged=logged)
    print(f"wrote {written[0]} and {len(figures)} figures over {len(scenes)} scenes")
    return metrics
