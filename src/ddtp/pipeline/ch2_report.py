"""Stage ``ch2_report``: Chapter 2's tables and figures from the ``ch2_results`` sweep over a_max.

- Table 2.2: percent improvement over the non-optimised input of the same duration, on the twin,
  the thesis's values beside ours (:func:`ddtp.optim.scores.table_2_2_rows`), and the retraining
  cycle's prediction σ per generation (:func:`ddtp.optim.scores.retraining_sigma_rows`, from the
  ``train`` metrics of generations 2 and 3);
- Figs 2.8 and 2.10a (letter r at the first ``optim.results.table_a_max``), 2.9 and 2.10b (the
  airfoil at ``optim.results.figure_a_max``, where it is a test shape;
  :func:`ddtp.plotting.chapter2.figs_on_the_twin`) and Fig. 2.6, the ANN's prediction σ on the
  optimised inputs over the sweep (:func:`ddtp.optim.scores.ann_sigma_curves`);
- Fig. 2.11, the accuracy/time trade-off per group (the four letters; the airfoil), with the
  non-optimised curve on the twin over a grid of T, and the headline numbers at each a_max
  (:func:`ddtp.optim.evaluation.tradeoff_on_twin`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ddtp.cli import StageContext
from ddtp.config.schema import Config
from ddtp.geometry.store import load_contours
from ddtp.io import read_json, write_json, write_text
from ddtp.model.ann import load_pair
from ddtp.names import CH2_GROUPS, checkpoint_name
from ddtp.optim.evaluation import tradeoff_on_twin
from ddtp.optim.scores import ann_sigma_curves, load_metrics, load_results, retraining_sigma_rows, table_2_2_rows
from ddtp.optim.tradeoff import baseline_grid, gain_metrics, headline_ranges
from ddtp.plant import StageTwin
from ddtp.plotting.chapter2 import fig_ann_sigma, fig_tradeoff, figs_on_the_twin
from ddtp.reports import load_thesis_results, render, table_metrics
from ddtp.tracking import publish


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    oc, tc, rate = cfg.optim, cfg.optim.tradeoff, float(cfg.plant.input_rate_hz)
    thesis = load_thesis_results(ctx.inp(cfg.paths.thesis_results))
    tables, figs, metrics_dir = (
        ctx.out(p) for p in (cfg.paths.tables_dir, cfg.paths.figures_dir, cfg.paths.metrics_dir)
    )
    contours = load_contours(ctx.inp(cfg.paths.geometry))
    a1, a_fig = float(oc.results.table_a_max[0]), float(oc.results.figure_a_max)
    figure_a_max = [a1, *([a_fig] if "airfoil" in oc.results.shapes else [])]  # a_fig: the airfoil's
    sweep = sorted({float(a) for a in tc.a_max})
    data = load_results(ctx.inp(cfg.paths.results_dir), figure_a_max + sweep)

    # Table 2.2, from the ch2_results metrics at the table's a_max
    results = load_metrics(ctx.inp(cfg.paths.metrics_dir), oc.results.table_a_max)
    rows, all_improve = table_2_2_rows(results, thesis["table_2_2"]["rows"])
    files = {k: ctx.inp(cfg.paths.metrics_dir) / f"train_{checkpoint_name(cfg.model.name, k)}.json" for k in (2, 3)}
    sigma_rows = retraining_sigma_rows({k: read_json(p) for k, p in files.items() if p.is_file()}, results)
    model = next(iter(results.values()))["model"]
    text = render("table_2_2.md.j2", model=model, rows=rows, all_improve=all_improve, sigma_rows=sigma_rows)
    write_text(tables / "table_2_2.md", text)
    table_2_2 = {"rows": rows, "all_improve": all_improve}
    write_json(metrics_dir / "table_2_2.json", table_2_2)

    # Figs 2.8-2.10 on the twin, Fig. 2.6 over the sweep
    airfoil = data[a_fig] if a_fig in figure_a_max else {}
    written = figs_on_the_twin(contours, data[a1], a1, airfoil, a_fig, oc.tolerance_m, rate, figs)
    models = load_pair(ctx.inp(oc.results.ann), history=cfg.model.history, rate_hz=rate)
    curves = ann_sigma_curves(models, {a: data[a] for a in sweep}, CH2_GROUPS)
    fig_ann_sigma(sweep, curves, oc.results.ann.rsplit("/", 1)[-1], figs / "fig_2_6_ann_sigma.png")
    sigmas = {f"{g}_ann_sigma_um_a_max_{a:g}": s for g, ys in curves.items() for a, s in zip(sweep, ys)}

    # Fig. 2.11 and the headline numbers
    twin, rng = StageTwin(cfg.plant), np.random.default_rng(oc.results.seed)
    grid = baseline_grid(tc.baseline_duration_range_s, tc.baseline_points)
    swept = {a: data[a] for a in sweep}
    points, curves_t = tradeoff_on_twin(swept, contours, CH2_GROUPS, oc.results.shapes, grid, oc, cfg.plant, twin, rng)
    fig_tradeoff(points, curves_t, figs / "fig_2_11_tradeoff.png")
    text = render(
        "ch2_tradeoff.md.j2",
        ann=", ".join(sorted({str(npz["model"]) for npz in swept.values()})),
        thesis=thesis["chapter_2_headlines"],
        groups=[{"name": g, "rows": r, "ranges": headline_ranges(r)} for g, r in points.items() if r],
    )
    write_text(tables / "ch2_tradeoff.md", text)
    tradeoff = {"points": points, "baseline_curves": curves_t}

    figures = [figs / f for f in [*written, "fig_2_6_ann_sigma.png", "fig_2_11_tradeoff.png"]]
    logged = {"all_improve": float(all_improve), **table_metrics("table_2_2", rows, ["shape", "a_max"])}
    publish(
        cfg,
        ctx,
        tradeoff,
        name="ch2_tradeoff",
        artifacts={
            "figures": figures,
            None: [tables / "table_2_2.md", tables / "ch2_tradeoff.md", metrics_dir / "table_2_2.json"],
        },
        logged={**logged, **sigmas, **gain_metrics(points)},
    )
    print(f"ch2_report: Table 2.2 ({len(rows)} rows), {len(figures)} figures, the trade-off at {len(sweep)} a_max")
    return {"table_2_2": table_2_2, "tradeoff": tradeoff}
