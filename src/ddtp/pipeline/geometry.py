"""Stage ``geometry``: the test cases (Fig. 2.2) and the regular training shapes (:mod:`ddtp.geometry.build`)."""

from __future__ import annotations

from typing import Any

from ddtp.cli import StageContext, config_group
from ddtp.config.schema import Config
from ddtp.geometry.build import build_geometries, check_times, kinematic_times
from ddtp.geometry.store import save_contours
from ddtp.io import write_json
from ddtp.plotting.chapter2 import fig_test_cases
from ddtp.tracking import stage_run

FIGURE = "fig_2_2_test_cases.png"


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    with config_group("geometry"):
        contours = build_geometries(cfg.geometry, cfg.plant, str(ctx.inp(cfg.paths.airfoil_dat)))
        kinds = {c.name: kind for c, kind in contours}
        times = kinematic_times(contours, cfg.geometry)
        check_times(times, kinds, cfg.geometry)

    save_contours(ctx.out(cfg.paths.geometry), contours)
    fig = ctx.out(cfg.paths.figures_dir) / FIGURE
    letter_list = [c for c, kind in contours if kind == "letter"]
    foil = next(c for c, kind in contours if kind == "airfoil")
    fig_test_cases(letter_list, foil, times, fig)
    metrics: dict[str, Any] = {
        "kinematic_time_s": times,
        "path_length_m": {c.name: c.length for c, kind in contours if kind in ("letter", "airfoil")},
        "training_shapes": sum(1 for _, kind in contours if kind == "training"),
        "a_max_m_s2": cfg.geometry.kinematics.a_max_m_s2,
    }
    metrics_file = ctx.out(cfg.paths.metrics_dir) / "geometry.json"
    write_json(metrics_file, metrics)
    with stage_run(cfg, ctx) as log:
        log.metrics({f"time_{k}_s": v for k, v in times.items()})
        log.metrics({"training_shapes": metrics["training_shapes"]})
        log.artifact(fig, "figures")
        log.artifact(metrics_file)
    summary = ", ".join(f"{k.removeprefix('letter_')} {v:.2f} s" for k, v in times.items())
    print(
        f"geometry: {len(contours)} contours ({metrics['training_shapes']} training shapes); kinematic times at "
        f"a_max = {cfg.geometry.kinematics.a_max_m_s2} m/s^2: {summary}"
    )
    return metrics
