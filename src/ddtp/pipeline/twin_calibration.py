"""Stage ``twin_calibration``: measure the twin against the thesis's machine (Sec. 1.2, 3.6).

Checks, with the measured values written to ``reports/twin_calibration.md``:

- the calibration letter (letter r) traced at constant speed in 0.783 s has an RMS deviation
  L2 (2.11b) inside the target range (thesis, experimental: 305.6 um);
- traced ``slow_factor`` times slower it stays below ``slow_rms_max_um``;
- the Y axis errs more than the X axis (it is heavier);
- repeated runs of one input differ by about 2 um (Table 1.1 repeatability).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ddtp.cli import StageContext
from ddtp.config.schema import Config
from ddtp.errors import DataError
from ddtp.geometry.contour import Contour, deviation_norms
from ddtp.geometry.references import constant_speed
from ddtp.geometry.store import load_contours
from ddtp.io import write_json, write_text
from ddtp.plant import StageTwin
from ddtp.plant.twin import settle_padding
from ddtp.plotting.chapter2 import fig_calibration
from ddtp.reports import load_thesis_results, markdown_table
from ddtp.tracking import stage_run

FIGURE = "twin_calibration.png"


def measure(
    cfg: Config, letter: Contour, seed: int = 0
) -> tuple[dict[str, Any], dict[str, tuple[np.ndarray, np.ndarray]]]:
    """Run the calibration experiments; returns the measured values and the traces."""
    cal = cfg.plant.calibration
    twin = StageTwin(cfg.plant)
    rate = cfg.plant.input_rate_hz
    rng = np.random.default_rng(seed)
    runs: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    values: dict[str, Any] = {}
    for label, duration in (("nominal", cal.duration_s), ("slow", cal.duration_s * cal.slow_factor)):
        r = settle_padding(constant_speed(letter, duration, rate), cal.settle_s, rate)
        g = twin.run([r], rng)[0]
        norms = deviation_norms(letter, g)
        err = g - r
        values[label] = {
            "duration_s": duration,
            "L1_um": norms.L1 * 1e6,
            "L2_um": norms.L2 * 1e6,
            "Linf_um": norms.Linf * 1e6,
            "tracking_sigma_x_um": float(err[:, 0].std() * 1e6),
            "tracking_sigma_y_um": float(err[:, 1].std() * 1e6),
        }
        runs[f"{label}: T = {duration:.3f} s, L2 = {norms.L2 * 1e6:.1f} µm"] = (r, g)
    r = constant_speed(letter, cal.duration_s, rate)
    reps = np.array(twin.run([r] * cal.repeat_runs, rng))
    spread = reps.std(axis=0, ddof=1).mean(axis=0)
    values["repeatability_um"] = {"x": float(spread[0] * 1e6), "y": float(spread[1] * 1e6)}
    lo, hi = cal.rms_range_um
    nominal = values["nominal"]
    values["checks"] = {
        "nominal_rms_in_range": bool(lo <= nominal["L2_um"] <= hi),
        "slow_rms_below_max": bool(values["slow"]["L2_um"] < cal.slow_rms_max_um),
        "y_errs_more_than_x": bool(nominal["tracking_sigma_y_um"] > nominal["tracking_sigma_x_um"]),
    }
    return values, runs


def report(values: dict[str, Any], cfg: Config, thesis_rms_um: float) -> str:
    cal = cfg.plant.calibration
    lo, hi = cal.rms_range_um
    rows = []
    for label in ("nominal", "slow"):
        v = values[label]
        rows.append(
            {
                "run": label,
                "T [s]": f"{v['duration_s']:.3f}",
                "L1 [µm]": v["L1_um"],
                "L2 [µm]": v["L2_um"],
                "L∞ [µm]": v["Linf_um"],
                "σ_x tracking [µm]": v["tracking_sigma_x_um"],
                "σ_y tracking [µm]": v["tracking_sigma_y_um"],
            }
        )
    checks = values["checks"]
    rep = values["repeatability_um"]
    lines = [
        "# Stage twin calibration",
        "",
        f"Measured by the `twin_calibration` stage on `{cal.letter}` traced at constant",
        "speed, r(t) = Ξ(tS/T). Parameters: `conf/plant/stage_twin.yaml`.",
        "",
        markdown_table(rows, list(rows[0].keys())),
        "| check | target | measured | holds |",
        "|---|---|---|---|",
        f"| L2 at T = {cal.duration_s} s | {lo}–{hi} µm (thesis, experimental: {thesis_rms_um} µm) | {values['nominal']['L2_um']:.1f} µm | {checks['nominal_rms_in_range']} |",
        f"| L2 at {cal.slow_factor:g}× slower | < {cal.slow_rms_max_um} µm | {values['slow']['L2_um']:.1f} µm | {checks['slow_rms_below_max']} |",
        f"| Y errs more than X | σ_y > σ_x | {values['nominal']['tracking_sigma_y_um']:.1f} > {values['nominal']['tracking_sigma_x_um']:.1f} µm | {checks['y_errs_more_than_x']} |",
        f"| repeatability ({cal.repeat_runs} runs of one input) | ≈ 2 µm (Table 1.1) | x {rep['x']:.2f}, y {rep['y']:.2f} µm | – |",
        "",
        "The third calibration target, that the best 4-state LTI model predicts at least 5× worse than the",
        "ANN on the same validation data, is measured by the `model_accuracy` stage (`reports/tables/table_2_1.md`).",
        "",
        f"![calibration runs](figures/{FIGURE})",
        "",
    ]
    return "\n".join(lines)


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    load_thesis_results(ctx.inp(cfg.paths.thesis_results))  # fail before any output if it is missing
    contours = load_contours(ctx.inp(cfg.paths.geometry))
    name = cfg.plant.calibration.letter
    if name not in contours:
        raise DataError(ctx.inp(cfg.paths.geometry), f"has no contour '{name}' (plant.calibration.letter)")
    values, runs = measure(cfg, contours[name])
    fig = ctx.out(cfg.paths.figures_dir) / FIGURE
    fig_calibration(contours[name], runs, fig)
    md = ctx.out(cfg.paths.reports_dir) / "twin_calibration.md"
    thesis = load_thesis_results(ctx.inp(cfg.paths.thesis_results))
    write_text(
        md, report(values, cfg, thesis["chapter_3_headlines"]["experimental_letter_r_0783s"]["non_optimized"][0])
    )
    metrics_file = ctx.out(cfg.paths.metrics_dir) / "twin_calibration.json"
    write_json(metrics_file, values)
    with stage_run(cfg, ctx) as log:
        log.metrics({f"{k}_{m}": v for k in ("nominal", "slow") for m, v in values[k].items()})
        log.metrics({f"repeatability_{k}_um": v for k, v in values["repeatability_um"].items()})
        log.artifact(md)
        log.artifact(fig, "figures")
        log.artifact(metrics_file)
    ok = all(values["checks"].values())
    print(
        f"twin_calibration: L2 {values['nominal']['L2_um']:.1f} um at {cfg.plant.calibration.duration_s} s, "
        f"{values['slow']['L2_um']:.1f} um slow; repeatability x {values['repeatability_um']['x']:.2f} "
        f"y {values['repeatability_um']['y']:.2f} um; checks {'all hold' if ok else 'FAIL: ' + str(values['checks'])}"
    )
    return values
