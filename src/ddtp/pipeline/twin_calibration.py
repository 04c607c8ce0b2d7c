"""Stage ``twin_calibration``: the twin against the thesis's machine (:mod:`ddtp.plant.calibration`).

Measures the calibration letter at constant speed (time-indexed rms, Fig. 3.11), the letters'
non-optimised curve (the T at which their pooled L2 reaches the thesis's 26 µm, Sec. 2.5), the axes'
tracking errors, repeatability and coupling, and stage 1 (2.8) on the letter at two a_max with the
identified linear model; writes ``reports/twin_calibration.md`` beside the thesis and fails when a
target is missed (``plant.calibration.fail_on_miss``).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from ddtp.cli import StageContext
from ddtp.config.schema import Config
from ddtp.errors import DataError
from ddtp.geometry.contour import Contour, deviation_norms
from ddtp.geometry.references import constant_speed
from ddtp.geometry.store import load_contours
from ddtp.ilc.obilc import rms_error_um
from ddtp.io import write_json, write_text
from ddtp.names import CH2_GROUPS
from ddtp.optim.stage1 import solve_stage1
from ddtp.optim.tradeoff import constant_speed_curve, time_at_accuracy
from ddtp.optim.two_stage import hold, project_input, stage1_problem
from ddtp.plant import StageTwin
from ddtp.plant.calibration import Check, enforce, twin_checks
from ddtp.plotting.chapter2 import fig_calibration
from ddtp.reports import load_thesis_results, markdown_table
from ddtp.sysid import LTIModel
from ddtp.tracking import stage_run

FIGURE = "twin_calibration.png"


def measure(
    cfg: Config, contours: dict[str, Contour], thesis: dict[str, Any], seed: int = 0
) -> tuple[dict[str, Any], dict[str, tuple[np.ndarray, np.ndarray]]]:
    """The twin's values :func:`ddtp.plant.calibration.twin_checks` checks (all but ``stage1``:
    :func:`stage1_times`), and the traces of Fig. ``FIGURE``."""
    cal, oc = cfg.plant.calibration, cfg.optim
    letter = contours[cal.letter]
    twin = StageTwin(cfg.plant)
    rate = float(cfg.plant.input_rate_hz)
    rng = np.random.default_rng(seed)
    values: dict[str, Any] = {}
    # the letter at constant speed, as the ILC's constant-speed start plays it (its input projected on the limits)
    xi = constant_speed(letter, cal.duration_s, rate)
    g = twin.run([project_input(xi, rate, oc, cfg.plant)], rng)[0]
    err = g - xi
    values["nominal"] = {
        "duration_s": cal.duration_s,
        "time_rms_um": rms_error_um(g, xi),
        "L2_um": deviation_norms(letter, g).L2 * 1e6,
        "tracking_sigma_x_um": float(err[:, 0].std() * 1e6),
        "tracking_sigma_y_um": float(err[:, 1].std() * 1e6),
    }
    runs = {f"T = {cal.duration_s:.3f} s: time-indexed rms {values['nominal']['time_rms_um']:.1f} µm": (xi, g)}
    # the letters' non-optimised curve, made as ch2_tradeoff makes it
    names = [n for n in CH2_GROUPS["letters"] if n in contours]
    tc = oc.tradeoff
    t_grid = np.geomspace(tc.baseline_duration_range_s[0], tc.baseline_duration_range_s[1], tc.baseline_points)
    settle = int(round(oc.settle_s * rate))
    l2 = constant_speed_curve(
        {n: contours[n] for n in names},
        t_grid,
        lambda c, t: hold(project_input(constant_speed(c, t, rate), rate, oc, cfg.plant), settle),
        lambda inputs, labels: twin.run(inputs, rng, names=labels),
    )
    dev = float(thesis["chapter_2_headlines"]["letters_tradeoff"]["deviation_um"])
    values["letters"] = {
        "shapes": names,
        "T_grid_s": [float(t) for t in t_grid],
        "L2_um": [v * 1e6 for v in l2],
        "deviation_um": dev,
        "T_at_deviation_s": time_at_accuracy(t_grid, np.array(l2) * 1e6, dev),
    }
    # repeatability: one input run repeat_runs times
    reps = np.array(twin.run([xi] * cal.repeat_runs, rng))
    spread = reps.std(axis=0, ddof=1).mean(axis=0)
    values["repeatability_um"] = {"x": float(spread[0] * 1e6), "y": float(spread[1] * 1e6)}
    # coupling: one axis traces the letter's component while the other holds its start, against both at
    # rest under the same noise draws (a fresh generator of one seed for each run), so the noise cancels
    rest = np.repeat(xi[:1], len(xi), axis=0)
    still = twin.run([rest], np.random.default_rng(seed + 1))[0]
    coupling = {}
    for resting, key in ((1, "x_to_y"), (0, "y_to_x")):
        r = xi.copy()
        r[:, resting] = xi[0, resting]
        out = twin.run([r], np.random.default_rng(seed + 1))[0]
        coupling[key] = float(np.sqrt(np.mean((out[:, resting] - still[:, resting]) ** 2)) * 1e6)
    values["coupling_um"] = coupling
    return values, runs


def stage1_times(cfg: Config, letter: Contour, lti: LTIModel) -> dict[str, Any]:
    """Stage 1 (2.8) on the calibration letter with the identified model at ``calibration.a_max_pair``."""
    cal = cfg.plant.calibration
    results = [
        solve_stage1(stage1_problem(letter, lti, dataclasses.replace(cfg.optim, a_max_m_s2=float(a)), cfg.plant))
        for a in cal.a_max_pair
    ]
    return {
        "a_max_m_s2": [float(a) for a in cal.a_max_pair],
        "T_s": [r.duration_s for r in results],
        "status": [str(r.status) for r in results],
        "converged": all(r.success for r in results),
        "ratio": results[1].duration_s / results[0].duration_s,
    }


def report(values: dict[str, Any], checks: list[Check], cfg: Config) -> str:
    cal = cfg.plant.calibration
    lt = values["letters"]
    curve = [{"T [s]": t, "pooled L2 [µm]": v} for t, v in zip(lt["T_grid_s"], lt["L2_um"])]
    lines = [
        "# Stage twin calibration",
        "",
        f"Measured by the `twin_calibration` stage, profile `{cfg.profile_name}`, against the thesis's machine "
        "(`data/raw/reference/thesis_results.yaml`). Parameters: `conf/plant/stage_twin.yaml`; targets: its "
        "`calibration`. A missed target fails the stage"
        + ("" if cal.fail_on_miss else " (not in this profile: `plant.calibration.fail_on_miss` is off)")
        + ".",
        "",
        markdown_table([c.row() for c in checks], ["check", "target", "measured", "holds"]),
        f"The letters ({', '.join(lt['shapes'])}) at constant speed, the same speed on each, their T summed and "
        "their L2 (2.11b) pooled (the non-optimised curve of Fig. 2.11):",
        "",
        markdown_table(curve, ["T [s]", "pooled L2 [µm]"], digits=2),
        "The models' targets (linear σ / ANN σ on the same validation data, the ANN's σ) are checked by the "
        "`model_accuracy` stage (`reports/tables/table_2_1.md`).",
        "",
        f"![calibration run](figures/{FIGURE})",
        "",
    ]
    return "\n".join(lines)


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    thesis = load_thesis_results(ctx.inp(cfg.paths.thesis_results))
    contours = load_contours(ctx.inp(cfg.paths.geometry))
    name = cfg.plant.calibration.letter
    if name not in contours:
        raise DataError(ctx.inp(cfg.paths.geometry), f"has no contour '{name}' (plant.calibration.letter)")
    lti = LTIModel.load(ctx.inp(cfg.paths.linear_model))
    values, runs = measure(cfg, contours, thesis)
    values["stage1"] = stage1_times(cfg, contours[name], lti)
    checks = twin_checks(values, cfg.plant.calibration, thesis)
    values["checks"] = {c.name: c.holds for c in checks}
    fig = ctx.out(cfg.paths.figures_dir) / FIGURE
    fig_calibration(contours[name], runs, fig)
    md = ctx.out(cfg.paths.reports_dir) / "twin_calibration.md"
    write_text(md, report(values, checks, cfg))
    metrics_file = ctx.out(cfg.paths.metrics_dir) / "twin_calibration.json"
    write_json(metrics_file, values)
    with stage_run(cfg, ctx) as log:
        log.metrics({f"nominal_{m}": v for m, v in values["nominal"].items()})
        if values["letters"]["T_at_deviation_s"] is not None:
            log.metrics({"letters_T_at_deviation_s": values["letters"]["T_at_deviation_s"]})
        log.metrics({f"repeatability_{k}_um": v for k, v in values["repeatability_um"].items()})
        log.metrics({f"coupling_{k}_um": v for k, v in values["coupling_um"].items()})
        log.metrics({"stage1_time_ratio": values["stage1"]["ratio"]})
        log.artifact(md)
        log.artifact(fig, "figures")
        log.artifact(metrics_file)
    held = sum(c.holds for c in checks)
    print(
        f"twin_calibration: {held} of {len(checks)} targets hold; "
        + "; ".join(f"{c.name}: {c.measured}" for c in checks)
    )
    enforce("twin_calibration", checks, cfg.plant.calibration.fail_on_miss)
    return values
