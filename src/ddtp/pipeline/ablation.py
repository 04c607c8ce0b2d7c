"""Stage ``ablation``: each departure of our two-stage problem from the thesis's (2.8) and (2.10),
switched back alone (``optim.ablation.variants``), on the test shapes at Table 2.2's a_max.

Every variant solves stage 1 -> stage 2 with the models of ``ch2_results`` and runs on the twin
(:func:`ddtp.optim.ablation.run_cases`); a case whose stage 1 did not converge gets no stage 2 and no
twin run, and a variant is compared with ours on the shapes both solved.  Writes
``<tables_dir>/ablation.md`` (per variant and a_max: T relative to ours, twin L2, solve time, how many
solves converged, the verdict), ``ablation.csv`` (every case) and ``<metrics_dir>/ablation.json``.
"""

from __future__ import annotations

from typing import Any

from ddtp.cli import StageContext, config_group
from ddtp.config.schema import Config
from ddtp.errors import DataError
from ddtp.geometry.store import load_contours
from ddtp.io import write_csv, write_text
from ddtp.model.ann import load_pair
from ddtp.optim.ablation import run_cases, settings_text, summarise, summary_metrics, variant_settings, verdict
from ddtp.reports import render
from ddtp.sysid import LTIModel
from ddtp.tracking import publish


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    ab = cfg.optim.ablation
    contours = load_contours(ctx.inp(cfg.paths.geometry))
    if missing := [s for s in ab.shapes if s not in contours]:
        raise DataError(ctx.inp(cfg.paths.geometry), f"holds no contour named {missing} (optim.ablation.shapes)")
    with config_group("optim.ablation"):
        variants = variant_settings(cfg.optim, ab.variants, ab.max_iterations)
    lti = LTIModel.load(ctx.inp(cfg.paths.linear_model))
    models = load_pair(
        ctx.inp(cfg.optim.results.ann), history=cfg.model.history, rate_hz=float(cfg.plant.input_rate_hz)
    )
    shapes = {s: contours[s] for s in ab.shapes}
    rows = run_cases(shapes, variants, ab.a_max, lti, models, cfg.plant, cfg.optim.results.seed, cfg.workers)
    summary = summarise(rows, list(variants), ab.a_max)
    lines = verdict(summary)
    tables = ctx.out(cfg.paths.tables_dir)
    settings = {v: settings_text(c) for v, c in ab.variants.items()}
    text = render("ablation.md.j2", shapes=ab.shapes, variants=settings, summary=summary, verdict=lines)
    write_text(tables / "ablation.md", text)
    write_csv(tables / "ablation.csv", rows)
    metrics = {"summary": summary, "verdict": lines}
    publish(cfg, ctx, metrics, artifacts={None: tables / "ablation.md"}, logged=summary_metrics(summary))
    print(f"ablation: {len(rows)} cases, {len(variants) - 1} variants -> {tables / 'ablation.md'}")
    return metrics
