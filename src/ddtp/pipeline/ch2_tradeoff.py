"""Stage ``ch2_tradeoff``: the accuracy/time trade-off of Sec. 2.5 (Fig. 2.11) and the headline numbers.

From the ``ch2_results`` stages over the a_max sweep (``optim.tradeoff.a_max``), per group (the four
letters together; the airfoil alone): the optimised, stage-1 and kinematic points, the non-optimised
curve on the twin over a grid of T (inputs projected onto the machine's input limits, as Table 2.2's
baseline) and the headline numbers at each a_max (:func:`ddtp.optim.tradeoff.tradeoff`).  Writes
``reports/figures/fig_2_11_tradeoff.png``, ``reports/tables/ch2_tradeoff.md`` and
``<metrics_dir>/ch2_tradeoff.json``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ddtp.cli import StageContext
from ddtp.config.schema import Config
from ddtp.geometry.store import load_contours
from ddtp.io import write_text
from ddtp.names import CH2_GROUPS
from ddtp.optim.evaluation import tradeoff_on_twin
from ddtp.optim.scores import load_results
from ddtp.optim.tradeoff import baseline_grid, gain_metrics, headline_ranges
from ddtp.plant import StageTwin
from ddtp.plotting.chapter2 import fig_tradeoff
from ddtp.reports import load_thesis_results, render
from ddtp.tracking import publish


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    oc, tc = cfg.optim, cfg.optim.tradeoff
    contours = load_contours(ctx.inp(cfg.paths.geometry))
    results = load_results(ctx.inp(cfg.paths.results_dir), sorted(float(a) for a in tc.a_max))
    twin, rng = StageTwin(cfg.plant), np.random.default_rng(oc.results.seed)
    grid = baseline_grid(tc.baseline_duration_range_s, tc.baseline_points)
    points, curves = tradeoff_on_twin(results, contours, CH2_GROUPS, oc.results.shapes, grid, oc, cfg.plant, twin, rng)
    fig = ctx.out(cfg.paths.figures_dir) / "fig_2_11_tradeoff.png"
    fig_tradeoff(points, curves, fig)
    table = ctx.out(cfg.paths.tables_dir) / "ch2_tradeoff.md"
    text = render(
        "ch2_tradeoff.md.j2",
        ann=", ".join(sorted({str(npz["model"]) for npz in results.values()})),
        thesis=load_thesis_results(ctx.inp(cfg.paths.thesis_results))["chapter_2_headlines"],
        groups=[{"name": g, "rows": rows, "ranges": headline_ranges(rows)} for g, rows in points.items() if rows],
    )
    write_text(table, text)
    out = {"points": points, "baseline_curves": curves}
    publish(cfg, ctx, out, artifacts={"figures": fig, None: table}, logged=gain_metrics(points))
    return out
