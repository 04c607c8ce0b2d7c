"""Stage ``ch2_tradeoff``: the accuracy/time trade-off of Sec. 2.5 (Fig. 2.11) and the headline numbers.

From the ``ch2_results`` stages over the a_max sweep (``optim.tradeoff.a_max``), per group
(the four letters together, as the thesis's "letters"; the airfoil alone):

- optimised (stage 2), stage 1 alone, and the kinematic time-optimal traversal, on the twin, and
  the optimised input's ANN prediction: L2 (2.11b) pooled over all output samples of the group
  against the group's total time T (the sum over its shapes);
- the non-optimised input r(t) = Xi(t S / T) on the twin over a grid of T (the same speed on every
  shape of a group), projected onto the machine's input limits like the baseline of Table 2.2.

Headline numbers at each a_max: the accuracy gain at equal time, 1 - L2_opt / L2_base(T_opt), and
the time at equal accuracy, T_opt / T_base(L2_opt), with L2_base(T) interpolated log-log on the
non-optimised curve (None where L2_opt is below the whole curve: beyond the T grid).
Writes ``reports/figures/fig_2_11_tradeoff.png``, ``reports/tables/ch2_tradeoff.md`` and
``<metrics_dir>/ch2_tradeoff.json``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ddtp.cli import StageContext
from ddtp.config.schema import Config
from ddtp.errors import DataError
from ddtp.geometry.contour import pooled_l2
from ddtp.geometry.references import constant_speed
from ddtp.geometry.store import load_contours
from ddtp.io import write_json, write_text
from ddtp.names import CH2_GROUPS as GROUPS
from ddtp.names import a_max_tag as tag
from ddtp.optim.tradeoff import compare_to_baseline, constant_speed_curve
from ddtp.optim.two_stage import hold, project_input
from ddtp.plant import StageTwin
from ddtp.plotting.chapter2 import fig_tradeoff
from ddtp.reports import load_thesis_results, markdown_table
from ddtp.tracking import stage_run


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    oc, rc = cfg.optim, cfg.optim.results
    contours = load_contours(ctx.inp(cfg.paths.geometry))
    rate = float(cfg.plant.input_rate_hz)
    settle = int(round(oc.settle_s * rate))
    tc = oc.tradeoff
    sweep = sorted(float(a) for a in tc.a_max)
    points: dict[str, list[dict[str, Any]]] = {g: [] for g in GROUPS}
    models: set[str] = set()
    for a in sweep:
        npath = ctx.inp(cfg.paths.results_dir) / f"{tag(a)}.npz"
        if not npath.is_file():
            raise DataError(npath, f"missing: run ch2_results at optim.a_max_m_s2={a:g} first (optim.tradeoff.a_max)")
        npz = np.load(npath)
        models.add(str(npz["model"]))
        for g, names in GROUPS.items():
            names = tuple(n for n in names if f"{n}/duration_s" in npz)
            if not names:
                continue
            row = {
                "a_max": a,
                "T_s": sum(float(npz[f"{n}/duration_s"]) for n in names),
                "T_kinematic_s": sum(float(npz[f"{n}/kinematic_duration_s"]) for n in names),
            }
            for kind in ("optimised", "stage1", "kinematic"):
                row[f"L2_{kind}_um"] = pooled_l2(contours, {n: npz[f"{n}/{kind}/gamma"] for n in names}) * 1e6
            if all(f"{n}/optimised/predicted" in npz for n in names):
                row["L2_predicted_um"] = pooled_l2(contours, {n: npz[f"{n}/optimised/predicted"] for n in names}) * 1e6
            points[g].append(row)
    # the non-optimised curve on the twin
    twin, rng = StageTwin(cfg.plant), np.random.default_rng(rc.seed)
    t_grid = np.geomspace(tc.baseline_duration_range_s[0], tc.baseline_duration_range_s[1], tc.baseline_points)
    curves: dict[str, dict[str, list[float]]] = {}
    for g, rows in points.items():
        if not rows:
            continue
        names = [n for n in GROUPS[g] if n in contours and n in rc.shapes]
        l2 = constant_speed_curve(
            {n: contours[n] for n in names},
            t_grid,
            lambda c, t: hold(project_input(constant_speed(c, t, rate), rate, oc, cfg.plant), settle),
            lambda inputs, labels, g=g: twin.run(inputs, rng, names=[f"{g} baseline {lab}" for lab in labels]),
        )
        curves[g] = {"T_s": [float(t) for t in t_grid], "L2_um": [v * 1e6 for v in l2]}
    # headline numbers
    for g, rows in points.items():
        if g not in curves:
            continue
        tb, lb = np.array(curves[g]["T_s"]), np.array(curves[g]["L2_um"])
        for row in rows:
            c = compare_to_baseline(row["T_s"], row["L2_optimised_um"], tb, lb)
            row["L2_baseline_same_T_um"] = c.pop("L2_baseline_same_T")
            row.update(c)
    fig_tradeoff(points, curves, ctx.out(cfg.paths.figures_dir) / "fig_2_11_tradeoff.png")
    thesis = load_thesis_results(ctx.inp(cfg.paths.thesis_results))["chapter_2_headlines"]
    text = _report(points, curves, thesis, ", ".join(sorted(models)))
    write_text(ctx.out(cfg.paths.tables_dir) / "ch2_tradeoff.md", text)
    out = {"points": points, "baseline_curves": curves}
    write_json(ctx.out(cfg.paths.metrics_dir) / "ch2_tradeoff.json", out)
    with stage_run(cfg, ctx) as log:
        for g, rows in points.items():
            for row in rows:
                if row.get("accuracy_gain_pct") is not None:
                    log.metrics({f"{g}_gain_pct_a_max_{row['a_max']:g}": row["accuracy_gain_pct"]})
        log.artifact(ctx.out(cfg.paths.figures_dir) / "fig_2_11_tradeoff.png", "figures")
        log.artifact(ctx.out(cfg.paths.tables_dir) / "ch2_tradeoff.md")
    return out


def _report(points: dict[str, list[dict[str, Any]]], curves: dict[str, Any], thesis: dict[str, Any], ann: str) -> str:
    cols = [
        "a_max",
        "T_s",
        "L2_optimised_um",
        "L2_predicted_um",
        "L2_stage1_um",
        "L2_baseline_same_T_um",
        "accuracy_gain_pct",
        "T_baseline_same_L2_s",
        "time_fraction_pct",
        "T_kinematic_s",
        "L2_kinematic_um",
    ]
    parts = [
        "# The accuracy/time trade-off (Fig. 2.11) and the headline numbers of Chapter 2\n\n",
        f"On the stage twin, ANN `{ann}`; L2 pooled over every output sample of a group, T summed over its shapes. "
        "Generated by `dvc repro ch2_tradeoff` from the `ch2_results` sweep.\n\n",
        f"Thesis: {thesis['accuracy_gain_same_time_pct'][0]}–{thesis['accuracy_gain_same_time_pct'][1]} % more accurate "
        f"at equal time; {thesis['time_fraction_same_accuracy_pct'][0]}–{thesis['time_fraction_same_accuracy_pct'][1]} % "
        f"of the time at equal accuracy; letters {thesis['letters_tradeoff']['nonoptimized_time_s']} s → "
        f"{thesis['letters_tradeoff']['optimized_time_s']} s at {thesis['letters_tradeoff']['deviation_um']} µm; "
        f"airfoil {thesis['airfoil_tradeoff']['time_reduction_pct']} % less time at {thesis['airfoil_tradeoff']['deviation_um']} µm.\n",
    ]
    for g, rows in points.items():
        if not rows:
            continue
        parts.append(f"\n## {g}\n\n" + markdown_table(rows, cols, 2))
        gains = [r["accuracy_gain_pct"] for r in rows if r.get("accuracy_gain_pct") is not None]
        fracs = [r["time_fraction_pct"] for r in rows if r.get("time_fraction_pct") is not None]
        parts.append(
            f"\nAccuracy gain at equal time: {min(gains):.0f}–{max(gains):.0f} %. "
            if gains
            else "\nAccuracy gain: n/a. "
        )
        parts.append(
            f"Time at equal accuracy: {min(fracs):.0f}–{max(fracs):.0f} % of the non-optimised input's.\n"
            if fracs
            else "Time at equal accuracy: beyond the non-optimised T grid.\n"
        )
    parts.append("\n`None`: outside the non-optimised curve's T grid (or its L2 never that low).\n")
    return "".join(parts)
