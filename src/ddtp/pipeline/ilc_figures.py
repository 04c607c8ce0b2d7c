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
from ddtp.ilc.findings import (
    AFTER,
    INIT_LABELS,
    assess_findings,
    campaign_cells,
    campaign_rows,
    init_label,
    seed_counts,
    stepsize_after,
    twin_marks,
    twin_reduction_after_9,
)
from ddtp.ilc.settings import samples_of
from ddtp.ilc.summary import read_campaign
from ddtp.io import write_csv, write_json, write_text
from ddtp.plotting.chapter3 import ilc_campaign_figures
from ddtp.reports import load_thesis_results, render
from ddtp.tracking import stage_run


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    ic = cfg.ilc
    rate = float(cfg.plant.input_rate_hz)
    th = load_thesis_results(ctx.inp(cfg.paths.thesis_results))["chapter_3_headlines"]
    folder = ctx.inp(cfg.paths.ilc_dir)
    data = {
        name: read_campaign(folder / f"{name}.npz", f"missing (expected campaign {name!r} written by ilc_campaign)")
        for name in ic.campaigns
    }
    summaries = {name: m for name, (m, _) in data.items()}
    figs = ctx.out(cfg.paths.figures_dir)
    written = ilc_campaign_figures(
        data,
        th,
        rate,
        ic.settings.c,
        {d: samples_of(ic.durations_s[d], rate) for d in ("main", "short")},
        figs,
        init_labels=INIT_LABELS,
        twin_marks=twin_marks(th),
        stepsize_after=stepsize_after(summaries),
        mark_iteration=AFTER,
    )
    rows = campaign_rows(summaries, th)
    findings = assess_findings(summaries, th["best_step_size_c"])
    tables = ctx.out(cfg.paths.tables_dir)
    write_csv(tables / "ilc_campaigns.csv", rows, float_format="%.3f")
    text = render(
        "ilc_campaigns.md.j2",
        profile=cfg.profile_name,
        eta0=ic.settings.eta0,
        disturbance_um=ic.processes["nl2"].disturbance_um,
        seed_counts=seed_counts(summaries),
        findings=findings,
        label=init_label,
        rows=campaign_cells(rows),
    )
    write_text(tables / "ilc_campaigns.md", text)
    reduction = twin_reduction_after_9(rows)
    metrics = {
        "figures": written,
        "rows": rows,
        "findings": findings.metrics(),
        "twin_non_optimised_reduction_after_9": reduction,
    }
    mpath = ctx.out(cfg.paths.metrics_dir) / "ilc_figures.json"
    write_json(mpath, metrics)
    with stage_run(cfg, ctx) as log:
        log.metrics({"figures": len(written), "runs": len(rows)})
        if reduction:
            log.metrics({"twin_non_optimised_reduction_after_9": reduction})
        for name in written:
            log.artifact(figs / name, "figures")
        log.artifact(tables / "ilc_campaigns.md", "tables")
        log.artifact(mpath)
    print(f"ilc_figures: {len(written)} figures, {len(rows)} runs; twin non-optimised ÷ after 9: {reduction}")
    return metrics
