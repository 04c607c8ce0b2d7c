"""Stage ``ilc_figures``: Figs 3.3-3.9, 3.11, 3.12 and the campaigns' table, beside the thesis.

Reads the campaigns of ``ilc_campaign`` (``<ilc_dir>/<campaign>.npz``, every campaign of
``ilc.campaigns``) and writes the figures (:func:`ddtp.plotting.chapter3.ilc_campaign_figures`) and
``<tables_dir>/ilc_campaigns.md`` / ``.csv``: per run, the rms before, after 9 iterations (the
thesis's experimental count) and after the last, mean ± sd over the seeds of the process noise,
beside the thesis's numbers where it gives them; above the table, the thesis's two findings of
Sec. 3.6 ("LM beats NL1", "c in 0.3–0.6 is best") tested on the seeds (:mod:`ddtp.ilc.findings`).
"""

from __future__ import annotations

from typing import Any

from ddtp.cli import StageContext
from ddtp.config.schema import Config
from ddtp.ilc.findings import campaigns_table, figure_marks
from ddtp.ilc.settings import samples_of
from ddtp.ilc.summary import read_campaigns
from ddtp.io import write_csv, write_text
from ddtp.plotting.chapter3 import ilc_campaign_figures
from ddtp.reports import load_thesis_results, render
from ddtp.tracking import publish


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    ic = cfg.ilc
    rate = float(cfg.plant.input_rate_hz)
    th = load_thesis_results(ctx.inp(cfg.paths.thesis_results))["chapter_3_headlines"]
    data = read_campaigns(ctx.inp(cfg.paths.ilc_dir), ic.campaigns, writer="ilc_campaign")
    summaries = {name: m for name, (m, _) in data.items()}
    samples = {d: samples_of(ic.durations_s[d], rate) for d in ("main", "short")}
    figs = ctx.out(cfg.paths.figures_dir)
    written = ilc_campaign_figures(data, th, rate, ic.settings.c, samples, figs, **figure_marks(summaries, th))
    table = campaigns_table(summaries, th)
    md, csv = ctx.out(cfg.paths.tables_dir) / "ilc_campaigns.md", ctx.out(cfg.paths.tables_dir) / "ilc_campaigns.csv"
    write_csv(csv, table.rows, float_format="%.3f")
    context = {"eta0": ic.settings.eta0, "disturbance_um": ic.processes["nl2"].disturbance_um}
    write_text(md, render("ilc_campaigns.md.j2", profile=cfg.profile_name, **context, **table.context()))
    metrics = {"figures": written, **table.metrics()}
    artifacts = {"figures": [figs / f for f in written], "tables": md}
    publish(cfg, ctx, metrics, artifacts=artifacts, logged={"figures": len(written), **table.logged()})
    print(f"ilc_figures: {len(written)} figures, {md.name}; twin ÷ after 9: {table.twin_reduction_after_9}")
    return metrics
