"""Stage ``report``: the results page, ``reports/index.md`` and the self-contained
``reports/index.html``, from the tables, figures and metrics the other stages wrote
(:mod:`ddtp.report`), and ``reports/index.json``: each claim's verdict."""

from __future__ import annotations

import os
from typing import Any

from ddtp.cli import StageContext, config_group
from ddtp.config.schema import Config
from ddtp.io import read_json, write_json, write_text
from ddtp.report import TIMING, Provenance, build_page, claims_summary, to_html
from ddtp.report.captions import load_captions
from ddtp.reports import load_thesis_results
from ddtp.tracking import git_commit, publish


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    reports = ctx.inp(cfg.paths.reports_dir)
    metrics = {p.stem: read_json(p) for p in sorted(ctx.inp(cfg.paths.metrics_dir).glob("*.json"))}
    figures = [os.path.relpath(p, reports) for p in sorted(ctx.inp(cfg.paths.figures_dir).glob("*.png"))]
    with config_group("report"):
        page, results = build_page(
            cfg.report,
            reports_dir=reports,
            thesis=load_thesis_results(ctx.inp(cfg.paths.thesis_results)),
            captions=load_captions(ctx.inp(cfg.paths.thesis_figures)),
            metrics=metrics,
            figures=figures,
            provenance=Provenance(cfg.profile_name, git_commit(ctx.root), metrics.get(TIMING)),
        )
    write_text(ctx.out(cfg.paths.report_md), page)
    html = ctx.out(cfg.paths.report_html)
    write_text(html, to_html(page, reports, cfg.report.title))
    summary = claims_summary(results)
    write_json(ctx.out(cfg.paths.report_json), summary)
    logged = {"claims": summary["claims"], "claims_reproduced": summary["reproduced"]}
    publish(cfg, ctx, artifacts={None: html}, logged=logged)
    print(f"report: {summary['reproduced']} of {summary['claims']} claims stand; {len(figures)} figures")
    return summary
