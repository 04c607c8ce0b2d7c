"""Stage ``geometry``: the test cases (Fig. 2.2) and the regular training shapes (:mod:`ddtp.geometry.build`)."""

from __future__ import annotations

from typing import Any

from ddtp.cli import StageContext, config_group
from ddtp.config.schema import Config
from ddtp.geometry.build import build_geometries, check_times, geometry_summary, kinematic_times
from ddtp.geometry.store import save_contours
from ddtp.plotting.chapter2 import fig_test_cases
from ddtp.tracking import publish

FIGURE = "fig_2_2_test_cases.png"


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    with config_group("geometry"):
        contours = build_geometries(cfg.geometry, cfg.plant, str(ctx.inp(cfg.paths.airfoil_dat)))
        times = kinematic_times(contours, cfg.geometry)
        check_times(times, {c.name: kind for c, kind in contours}, cfg.geometry)
    save_contours(ctx.out(cfg.paths.geometry), contours)
    fig = ctx.out(cfg.paths.figures_dir) / FIGURE
    letters = [c for c, kind in contours if kind == "letter"]
    fig_test_cases(letters, next(c for c, kind in contours if kind == "airfoil"), times, fig)
    metrics = geometry_summary(contours, times, cfg.geometry.kinematics.a_max_m_s2)
    logged = {f"time_{k}_s": v for k, v in times.items()} | {"training_shapes": metrics["training_shapes"]}
    publish(cfg, ctx, metrics, artifacts={"figures": fig}, logged=logged)
    print(f"geometry: {len(contours)} contours ({metrics['training_shapes']} training shapes) -> {cfg.paths.geometry}")
    return metrics
