"""Stage ``ch2_tradeoff``: the accuracy/time trade-off of Sec. 2.5 (Fig. 2.11) and the headline numbers.

From the ``ch2_results`` stages over the a_max sweep (``optim.tradeoff.a_max``), per group (the four
letters together; the airfoil alone): the optimised, stage-1 and kinematic points
(:func:`ddtp.optim.tradeoff.tradeoff_points`), the non-optimised curve on the twin over a grid of T
(:func:`ddtp.optim.tradeoff.baseline_curves`, inputs projected onto the machine's input limits as
Table 2.2's baseline), and the headline numbers at each a_max (:func:`ddtp.optim.tradeoff.add_comparisons`).
Writes ``reports/figures/fig_2_11_tradeoff.png``, ``reports/tables/ch2_tradeoff.md`` and
``<metrics_dir>/ch2_tradeoff.json``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ddtp.cli import StageContext
from ddtp.config.schema import Config
from ddtp.geometry.store import load_contours
from ddtp.io import read_npz, write_json, write_text
from ddtp.names import CH2_GROUPS as GROUPS
from ddtp.names import a_max_tag as tag
from ddtp.optim.tradeoff import add_comparisons, baseline_curves, baseline_grid, headline_ranges, tradeoff_points
from ddtp.optim.two_stage import constant_speed_input
from ddtp.plant import StageTwin
from ddtp.plotting.chapter2 import fig_tradeoff
from ddtp.reports import load_thesis_results, render
from ddtp.tracking import stage_run


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    oc, tc = cfg.optim, cfg.optim.tradeoff
    contours = load_contours(ctx.inp(cfg.paths.geometry))
    missing = "missing: run ch2_results at optim.a_max_m_s2={:g} first (optim.tradeoff.a_max)"
    results = {
        a: read_npz(ctx.inp(cfg.paths.results_dir) / f"{tag(a)}.npz", missing.format(a))
        for a in sorted(float(a) for a in tc.a_max)
    }
    points = tradeoff_points(results, contours, GROUPS)
    groups = {
        g: [n for n in GROUPS[g] if n in contours and n in oc.results.shapes] for g, rows in points.items() if rows
    }
    twin, rng = StageTwin(cfg.plant), np.random.default_rng(oc.results.seed)
    curves = baseline_curves(
        groups,
        contours,
        baseline_grid(tc.baseline_duration_range_s, tc.baseline_points),
        lambda c, t: constant_speed_input(c, t, oc, cfg.plant),
        lambda g, inputs, labels: twin.run(inputs, rng, names=[f"{g} baseline {lab}" for lab in labels]),
    )
    add_comparisons(points, curves)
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
    write_json(ctx.out(cfg.paths.metrics_dir) / "ch2_tradeoff.json", out)
    with stage_run(cfg, ctx) as log:
        for g, rows in points.items():
            for row in rows:
                if row.get("accuracy_gain_pct") is not None:
                    log.metrics({f"{g}_gain_pct_a_max_{row['a_max']:g}": row["accuracy_gain_pct"]})
        log.artifact(fig, "figures")
        log.artifact(table)
    return out
