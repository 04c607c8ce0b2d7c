"""Stage ``drone_report``: Figs 4.1, 4.2, 4.5-4.8 (the first of ``drone.scenes``, the thesis's simulation),
4.9-4.10 (each further scene, its warehouse experiment), 4.11-4.12 (every scene: its independent survey
and the LiDAR surfaces against it) and ``reports/tables/volume.md`` (per scene and planner: relative
volume error and sigma^V / mu^V over the seeds, the +-2 sigma coverage, the budget flown) beside the
thesis's Sec. 4.6 numbers."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ddtp.cli import StageContext
from ddtp.config.schema import Config
from ddtp.drone.localisation import pose_covariance, q_pos
from ddtp.drone.survey import gridded, height_differences
from ddtp.io import atomic_path, write_json, write_text
from ddtp.pipeline.drone_common import (
    FREE_FILE,
    PLANNERS,
    SURVEY_FILE,
    TERRAIN_FILE,
    flight_file,
    free_from,
    load_npz,
    planner_verdict,
    scene_dir,
    summary,
    terrain_from,
)
from ddtp.plotting.chapter4 import (
    fig_camera_view,
    fig_maps,
    fig_scene,
    fig_survey,
    fig_survey_heights,
    fig_truth_qpos,
    fig_volume,
)
from ddtp.reports import fmt, load_thesis_results, markdown_table, table_metrics
from ddtp.tracking import stage_run

ESTIMATORS = {"thesis": "", "calibrated": "cal_"}  # the table's name -> the metrics' prefix
FIGS = {
    "square_wave": "fig_4_6_maps_square_wave.png",
    "greedy": "fig_4_7_maps_greedy.png",
    "receding_horizon": "fig_4_7b_maps_receding_horizon.png",
}


def calibration_note(num: dict[tuple[str, str], dict[str, float]], th_sig: str, th_err: str, span: Any) -> list[str]:
    """What the measured errors say of sigma^V (worded from the numbers, whichever way they fall)."""
    lines = [
        f"**σ^V against the errors.** The volume error is {span('error_over_sigma', '.1f')} σ^V (mean over the seeds); "
        f"the cells' true errors are {span('cell_rms_error_cm', '.1f')} cm rms against an implied σ of "
        f"{span('cell_sigma_cm', '.2f')} cm per cell, after {span('returns', '.0f')} returns."
    ]
    over = [f"{sc} {p.replace('_', ' ')}" for (sc, p), v in num.items() if v["error_over_sigma"] > 2.0]
    if over:
        lines += [
            f"σ^V is overconfident for {', '.join(over)}: (4.15) fuses every return as an independent measurement of every grid point",
            "within γl, with the terrain between them as white noise σ_t²(e^{s/l} − 1); but that terrain is the same for",
            "every return near a spot, so the grid's smoothing error does not average away as the variances do.",
            "Where a strip of cells stays unseen, their prior variance dominates σ^V instead (cells_seen_pct).",
        ]
    ok = [
        f"{sc} {p.replace('_', ' ')}"
        for (sc, p), v in num.items()
        if 0.5 <= v["cal_error_over_sigma"] <= 1.3 and v["cal_coverage"] >= 0.9 and v["cal_abs_err"] <= v["abs_err"]
    ]
    lines += [
        f"**The calibrated σ^V.** Its error is {span('cal_error_over_sigma', '.2f')} σ^V (mean over the seeds), with "
        f"±2σ^V coverage {span('cal_coverage', '.0%')} and a mean |error| of {span('cal_abs_err', '.2f')} % (thesis "
        f"estimator: {span('abs_err', '.2f')} %). Calibrated as asked (mean |error| / σ^V in 0.5–1.3, coverage ≥ 90 %, "
        f"|error| no worse than the thesis's) for: {', '.join(ok) if ok else 'none'} of the scenes' planners.",
        "",
    ]
    lines += [
        "On a flat floor with white range noise, where (4.15)'s assumptions hold, σ^V matches the error's scatter",
        f"(`tests/test_drone.py`). The thesis reports σ^V/μ^V of {th_sig} % beside errors of {th_err} % (greedy, square",
        "wave), one run each.",
        "",
    ]
    return lines


def _maps_figure(index: int, scene: str, planner: str) -> str:
    """Figs 4.6 / 4.7 for the first scene (the thesis's simulation), 4.9 / 4.10 for any further one."""
    if index == 0:
        return FIGS[planner]
    number = {"square_wave": "4_9", "greedy": "4_10", "receding_horizon": "4_10b"}[planner]
    return f"fig_{number}_maps_{scene}_{planner}.png"


def _snapshots(flight: dict[str, np.ndarray]) -> dict[int, dict[str, np.ndarray]]:
    return {
        int(k.split("/")[0][8:]): {"mean": flight[k], "sd": flight[k.replace("/mean", "/sd")]}
        for k in flight
        if k.startswith("snapshot") and k.endswith("/mean")
    }


def _scene_figures(
    cfg: Config,
    figs: Path,
    index: int,
    scene: str,
    sdir: Path,
    flights: dict[str, dict[str, np.ndarray]],
    s0: dict[str, int],
) -> dict[str, np.ndarray]:
    """One scene's figures; returns each planner's Fig. 4.12 height differences to the survey (first seed)."""
    dc = cfg.drone
    tz, fz = (
        load_npz(sdir / TERRAIN_FILE, f"drone_terrain@{scene}"),
        load_npz(sdir / FREE_FILE, f"drone_localisation@{scene}"),
    )
    points = load_npz(sdir / SURVEY_FILE, f"drone_terrain@{scene}")["points"]
    terrain, v_true = terrain_from(tz), float(tz["volume_m3"])
    x0, x1, y0, y1 = terrain.extent_m
    if index == 0:
        free = free_from(fz, dc)
        start = np.array([*dc.start_xy, dc.localisation.altitude_m])
        fig_scene(terrain.x_m, terrain.y_m, terrain.heights_m, fz["features"], start, figs / "fig_4_1_scene.png")
        chi = np.array([*start, float(free.yaw), 0.0, 0.0])  # (x, y, z, yaw, pitch, roll): hovering at the start
        uv, vis = dc.camera.project(chi, fz["features"])
        sigma, _ = pose_covariance(dc.camera, chi, fz["features"], dc.flight.min_features)
        fig_camera_view(
            uv,
            vis,
            dc.camera.width_px,
            dc.camera.height_px,
            f"Fig. 4.2: the camera's image at the start ({start[0]:g}, {start[1]:g}, {start[2]:g}) m, yaw "
            f"{np.degrees(float(free.yaw)):g}°: q_pos (4.7) = {q_pos(sigma):.1f} 1/m",
            figs / "fig_4_2_camera_view.png",
        )
        xx, yy = np.meshgrid(free.xs, free.ys)
        free_map = free.free(np.column_stack([xx.ravel(), yy.ravel()])).reshape(xx.shape)
        fig_truth_qpos(
            terrain.x_m,
            terrain.y_m,
            terrain.heights_m,
            free.xs,
            free.ys,
            free.q,
            free_map,
            fz["no_fly"],
            {p: flights[p][f"seed{s0[p]}/waypoints"] for p in PLANNERS},
            free.z,
            figs / "fig_4_5_truth_qpos.png",
            yaw=free.yaw,
        )
        fig_volume(
            {
                p: (
                    flights[p][f"seed{s0[p]}/samples"],
                    flights[p][f"seed{s0[p]}/volume_m3"],
                    flights[p][f"seed{s0[p]}/volume_sd_m3"],
                )
                for p in PLANNERS
            },
            v_true,
            figs / "fig_4_8_volume.png",
        )
    diffs: dict[str, np.ndarray] = {}
    band = tuple(dc.survey.compare_y_m)
    gx = gy = None
    for p in PLANNERS:
        snaps = _snapshots(flights[p])
        if not snaps:
            continue
        ny, nx = snaps[max(snaps)]["mean"].shape
        ex, ey = np.linspace(x0, x1, nx + 1), np.linspace(y0, y1, ny + 1)
        gx, gy = 0.5 * (ex[1:] + ex[:-1]), 0.5 * (ey[1:] + ey[:-1])
        fig_maps(
            gx,
            gy,
            snaps,
            flights[p][f"seed{s0[p]}/waypoints"],
            f"{scene}: {p.replace('_', ' ')} (seed {s0[p]})",
            figs / _maps_figure(index, scene, p),
        )
        diffs[p] = height_differences(gx, gy, snaps[max(snaps)]["mean"], points, band)  # type: ignore[arg-type]
    if gx is not None:
        tx, ty = np.meshgrid(terrain.x_m, terrain.y_m)
        truth = gridded(np.column_stack([tx.ravel(), ty.ravel(), terrain.heights_m.ravel()]), ex, ey)  # nodes' mean
        fig_survey(
            ex,
            ey,
            gridded(points, ex, ey),
            truth,
            band,
            f"Fig 4.11: {scene}, the independent survey",
            figs / f"fig_4_11_survey_{scene}.png",
        )
        fig_survey_heights(
            {p: diffs[p] for p in ("square_wave", "greedy") if p in diffs},
            band,
            f"Fig 4.12: {scene}, LiDAR surfaces against the survey",
            figs / f"fig_4_12_survey_heights_{scene}.png",
        )
    return diffs


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    dc = cfg.drone
    thesis = load_thesis_results(ctx.inp(cfg.paths.thesis_results))["chapter_4_headlines"]
    figs = ctx.out(cfg.paths.figures_dir)
    rows, flight_rows, num, sums_all, scene_lines, verdicts = [], [], {}, {}, [], []
    for index, scene in enumerate(dc.scenes):
        sdir = ctx.inp(scene_dir(cfg.paths.drone_dir, scene))
        tz = load_npz(sdir / TERRAIN_FILE, f"drone_terrain@{scene}")
        terrain, v_true = terrain_from(tz), float(tz["volume_m3"])
        x0, x1, y0, y1 = terrain.extent_m
        flights = {p: load_npz(sdir / flight_file(p), f"drone_flight@{scene}-{p}") for p in PLANNERS}
        sums = {p: summary(a) for p, a in flights.items()}
        sums_all[scene] = sums
        s0 = {p: sums[p]["seeds"][0] for p in PLANNERS}
        diffs = _scene_figures(cfg, figs, index, scene, sdir, flights, s0)
        survey_npz = load_npz(sdir / SURVEY_FILE, f"drone_terrain@{scene}")
        sq = sums["square_wave"]
        scene_lines.append(
            f"- **{scene}**: {x1 - x0:.1f} × {y1 - y0:.1f} m, true volume (4.1) V = {v_true:.2f} m³, "
            f"σ_t = {float(tz['sigma_t']):.3f}; {sq['steps']} steps of R = {sq['step_m']:.2f} m; seeds "
            f"{', '.join(map(str, sq['seeds']))}; its survey: {len(survey_npz['points'])} points, scale error "
            f"{float(survey_npz['scale_error']):+.4f}."
        )
        verdicts.append(f"- {scene}: " + planner_verdict({p: sums[p]["per_seed"] for p in PLANNERS}))
        snaps0 = _snapshots(flights["square_wave"])
        ny, nx = snaps0[max(snaps0)]["mean"].shape if snaps0 else (1, 1)
        cell_area = (x1 - x0) * (y1 - y0) / (nx * ny)
        for p in PLANNERS:
            s = sums[p]
            ps = s["per_seed"]
            num[(scene, p)] = {
                "returns": float(np.mean([q["samples"] for q in ps])),
                "cell_sigma_cm": 100 * float(np.mean([q["sigma_v_m3"] for q in ps])) / (cell_area * np.sqrt(nx * ny)),
                "cell_rms_error_cm": 100 * float(np.mean([q["cell_rms_error_m"] for q in ps])),
                "error_over_sigma": s["error_over_sigma_mean"],
                "cal_error_over_sigma": s["cal_error_over_sigma_mean"],
                "cal_coverage": s["cal_coverage_2sigma"],
                "abs_err": s["abs_rel_error_pct_mean"],
                "cal_abs_err": s["cal_abs_rel_error_pct_mean"],
            }
            th = thesis.get(p, {}) if index == 0 else {}
            for est, pre in ESTIMATORS.items():
                thesis_row = pre == "" and bool(th)
                rows.append(
                    {
                        "scene": scene,
                        "planner": p.replace("_", " "),
                        "estimator": est,
                        "seeds": len(ps),
                        "rel_error_pct": f"{s[pre + 'rel_error_pct_mean']:+.2f} ± {s[pre + 'rel_error_pct_sd']:.2f}",
                        "abs_rel_error_pct": fmt(s[pre + "abs_rel_error_pct_mean"], 2),
                        "thesis_rel_error_pct": fmt(th.get("relative_error_pct"), 2) if thesis_row else "–",
                        "sigma_over_mu_pct": f"{s[pre + 'sigma_over_mu_pct_mean']:.3f} ± {s[pre + 'sigma_over_mu_pct_sd']:.3f}",
                        "thesis_sigma_over_mu_pct": fmt(th.get("sigma_over_mu_pct"), 2) if thesis_row else "–",
                        "error_over_sigma": fmt(s[pre + "error_over_sigma_mean"], 2),
                        "coverage_2sigma": f"{sum(q[pre + 'within_2sigma'] for q in ps)}/{len(ps)}",
                    }
                )
            d = diffs.get(p, np.zeros(0))
            flight_rows.append(
                {
                    "scene": scene,
                    "planner": p.replace("_", " "),
                    "sigma_full_over_mu_pct": fmt(float(np.mean([q["sigma_full_over_mu_pct"] for q in ps])), 3),
                    "coverage_2sigma_full": f"{sum(q['within_2sigma_full'] for q in ps)}/{len(ps)}",
                    "cal_pose_sigma_m3": fmt(float(np.mean([q["cal_pose_sigma_m3"] for q in ps])), 3),
                    "cal_gp_sigma_m3": fmt(float(np.mean([q["cal_gp_sigma_m3"] for q in ps])), 3),
                    "cal_seen_error_over_sigma": fmt(
                        float(np.mean([abs(q["cal_seen_error_m3"]) / q["cal_seen_sigma_m3"] for q in ps])), 2
                    ),
                    "cal_seen_coverage_2sigma": f"{sum(abs(q['cal_seen_error_m3']) <= 2 * q['cal_seen_sigma_m3'] for q in ps)}/{len(ps)}",
                    "cal_unseen_cells": fmt(float(np.mean([q["cal_unseen_cells"] for q in ps])), 0),
                    "cal_unseen_sigma_m3": fmt(float(np.mean([q["cal_unseen_sigma_m3"] for q in ps])), 3),
                    "cal_unseen_error_m3": fmt(float(np.mean([q["cal_unseen_error_m3"] for q in ps])), 3),
                    "cells_seen_pct": fmt(100 * float(np.mean([q["cells_seen"] for q in ps])), 1),
                    "cell_rms_error_cm": fmt(num[(scene, p)]["cell_rms_error_cm"], 1),
                    "cell_sigma_cm": fmt(num[(scene, p)]["cell_sigma_cm"], 2),
                    "survey_median_cm": fmt(100 * float(np.median(d)), 1) if d.size else "–",
                    "survey_rms_cm": fmt(100 * float(np.sqrt(np.mean(d**2))), 1) if d.size else "–",
                    "survey_p99_cm": fmt(100 * float(np.percentile(np.abs(d), 99)), 1) if d.size else "–",
                    "path_m": fmt(float(np.mean([q["path_length_m"] for q in ps])), 1),
                    "returns": f"{np.mean([q['samples'] for q in ps]):.0f}",
                    "flight_s": fmt(float(np.mean([q["flight_s"] for q in ps])), 0),
                    "plan_s": fmt(float(np.mean([q["timings_s"]["plan"] for q in ps])), 2),
                }
            )
    cols, flight_cols = list(rows[0]), list(flight_rows[0])

    th_sig = " and ".join(f"{thesis[p]['sigma_over_mu_pct']:g}" for p in ("greedy", "square_wave"))
    th_err = " and ".join(f"{thesis[p]['relative_error_pct']:g}" for p in ("greedy", "square_wave"))

    def span(key: str, f: str) -> str:
        vals = [v[key] for v in num.values()]
        return f"{min(vals):{f}}–{max(vals):{f}}"

    tables = ctx.out(cfg.paths.tables_dir)
    with atomic_path(tables / "volume.csv") as tmp:
        pd.DataFrame(rows).to_csv(tmp, index=False)
    with atomic_path(tables / "volume_flights.csv") as tmp:
        pd.DataFrame(flight_rows).to_csv(tmp, index=False)
    band = tuple(dc.survey.compare_y_m)
    lines = [
        "# Chapter 4: volume estimation, per scene and planner (Sec. 4.6, 4.7)",
        "",
        f"Measured by the `drone_flight` and `drone_report` stages, profile `{cfg.profile_name}`. Every planner flies "
        f"the same budget at z = {dc.localisation.altitude_m:g} m, yaw {dc.localisation.yaw_rad:g}, from "
        f"({dc.start_xy[0]:g}, {dc.start_xy[1]:g}) m; the LiDAR samples {dc.lidar.samples_per_s:g}/s; a seed draws "
        "the vision, IMU and LiDAR noise. The scenes (`conf/drone/scene/`):",
        "",
        *scene_lines,
        "",
        "Two estimators from the same returns of every flight: **thesis**, the height grid (4.15) and",
        "the sparse GP (4.13) with σ^V from the sum of the cells' variances; **calibrated** (`ddtp.drone.volume`):",
        "a plane through each cell's own returns, a two-scale GP with hyperparameters fitted to them for the",
        "unseen cells, and the error the pose shares across returns, propagated through the drone's filters.",
        "",
        "- **rel_error_pct**: (μ^V − V) / V over the seeds, mean ± standard deviation (thesis: one run);",
        "  **abs_rel_error_pct**: its mean magnitude.",
        "- **sigma_over_mu_pct**: σ^V / μ^V, mean ± standard deviation over the seeds.",
        "- **error_over_sigma**: |μ^V − V| / σ^V, mean over the seeds (about 0.8 if σ^V were right).",
        "- **coverage_2sigma**: seeds whose true V lies within μ^V ± 2σ^V.",
        "",
        markdown_table(rows, cols, digits=2),
        "",
        "The flights:",
        "",
        "- **sigma_full_over_mu_pct**, **coverage_2sigma_full**: the thesis estimator with the global GP's",
        "  A·sqrt(1ᵀ Σ^f* 1), the covariances between cells included; **cal_pose_sigma_m3**, **cal_gp_sigma_m3**:",
        "  the calibrated σ^V's two parts (the shared pose error; the cells' own and the unseen cells').",
        "- **cal_seen_error_over_sigma**, **cal_seen_coverage_2sigma**: the calibrated estimate's error over the cells",
        "  with returns (A Σ (y_c − true cell mean)) against its σ without the unseen cells' share, as error_over_sigma",
        "  and coverage_2sigma are for the whole; **cal_unseen_cells**, **cal_unseen_sigma_m3**, **cal_unseen_error_m3**:",
        "  the cells without returns, the GP's σ of their sum and its actual (signed, mean) error. The unseen cells'",
        "  error is nearly the same on every seed of a scene (the same terrain, unseen by the same path): one draw,",
        "  so a scene's seeds test that share of σ^V once, not ten times.",
        "- **cells_seen_pct**: cells whose grid variance fell below 1 % of the prior's; **cell_rms_error_cm**: rms of",
        "  the thesis's final GP mean minus each cell's true mean height (a check against the truth, never used by",
        "  the estimators); **cell_sigma_cm**: the rms σ per cell that the thesis's σ^V implies, σ^V / (A sqrt(cells)).",
        f"- **survey_median_cm**, **survey_rms_cm**, **survey_p99_cm**: Fig. 4.12's comparison, the first seed's final GP "
        f"surface (the thesis's) interpolated at the independent survey's points with {band[0]:g} ≤ y ≤ {band[1]:g} m, "
        "minus their heights: median, rms and the 99th percentile of its magnitude (the thesis saw deviations up to ± 2 m).",
        "- **path_m**, **returns**, **flight_s**: the budget actually flown (the square wave cuts its corners, so",
        "  its path is a little shorter); **plan_s**: planning time per flight.",
        "",
        markdown_table(flight_rows, flight_cols, digits=2),
        "",
        "The receding-horizon planner is beyond the thesis (its future work); it has no thesis value, nor has",
        "any scene but the first (the thesis's simulation: its warehouse had no ground truth).",
        "",
        "A scene's seeds share its terrain, so the unseen cells' error is one draw per scene (cal_unseen_error_m3);",
        "σ^V over many terrains: `volume_calibration.md` (the `drone_calibration` stage).",
        "",
        "A planner beyond both of the thesis's, on the calibrated estimate over the seeds:",
        "",
        *verdicts,
        "",
        *calibration_note(num, th_sig, th_err, span),
        "",
    ]
    write_text(tables / "volume.md", "\n".join(lines))
    keys = (
        "rel_error_pct_mean",
        "rel_error_pct_sd",
        "abs_rel_error_pct_max",
        "sigma_over_mu_pct_mean",
        "error_over_sigma_mean",
        "coverage_2sigma",
        "coverage_2sigma_full",
        "cal_rel_error_pct_mean",
        "cal_rel_error_pct_sd",
        "cal_abs_rel_error_pct_mean",
        "cal_sigma_over_mu_pct_mean",
        "cal_error_over_sigma_mean",
        "cal_coverage_2sigma",
        "fusion_measurements_per_s",
        "flight_wall_s_median",
    )
    metrics = {scene: {p: {k: sums[p][k] for k in keys} for p in PLANNERS} for scene, sums in sums_all.items()}
    with stage_run(cfg, ctx) as log:
        mpath = ctx.out(cfg.paths.metrics_dir) / "drone_report.json"
        write_json(mpath, metrics)
        log.metrics(table_metrics("volume", rows, ["scene", "planner", "estimator"]))  # every cell
        log.metrics(table_metrics("volume_flights", flight_rows, ["scene", "planner"]))
        log.artifact(tables / "volume.md")
        log.artifact(tables / "volume.csv")
        log.artifact(tables / "volume_flights.csv")
        for f in sorted(figs.glob("fig_4_*.png")):
            if not f.name.startswith("fig_4_4_slopes"):  # drone_terrain's
                log.artifact(f, "figures")
    print(markdown_table(rows, cols, digits=2))
    print(markdown_table(flight_rows, flight_cols, digits=2))
    return metrics
