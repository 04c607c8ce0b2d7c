"""Stage ``ablation``: each departure of our two-stage problem from the thesis's (2.8) and (2.10),
switched back alone (``optim.ablation.variants``), on the test shapes at Table 2.2's a_max.

Every variant (:func:`ddtp.optim.ablation.variant_settings`) solves stage 1 -> stage 2 with the same
models as ``ch2_results`` and runs its input on the twin (one seeded noise stream per variant, the
cases in the same order), so the rows differ only in the settings a variant changes.  A case whose
stage 1 did not converge (IPOPT's iteration budget, or infeasible) has no answer: it gets no stage 2
and no twin run, and the means compare a variant with ours on the shapes both solved (refining such a
case's last iterate, often many times too long, cost most of this stage's time and scored a trajectory
no user would be handed).  Writes ``<tables_dir>/ablation.md`` (per variant and a_max: T relative to
ours, twin L2, solve time, how many solves converged), ``ablation.csv`` (every case) and
``<metrics_dir>/ablation.json``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from omegaconf import OmegaConf

from ddtp.cli import StageContext, config_group
from ddtp.config.schema import Config
from ddtp.errors import DataError
from ddtp.geometry.store import load_contours
from ddtp.io import write_csv, write_json, write_text
from ddtp.model.ann import load_pair
from ddtp.optim.ablation import case_rows, settings_text, summarise, variant_settings, verdict
from ddtp.optim.two_stage import optimise_many
from ddtp.plant import StageTwin
from ddtp.reports import render
from ddtp.sysid import LTIModel
from ddtp.tracking import stage_run


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    ab = cfg.optim.ablation
    contours = load_contours(ctx.inp(cfg.paths.geometry))
    missing = [s for s in ab.shapes if s not in contours]
    if missing:
        raise DataError(ctx.inp(cfg.paths.geometry), f"holds no contour named {missing} (optim.ablation.shapes)")
    with config_group("optim.ablation"):
        variants = variant_settings(cfg.optim, ab.variants, ab.max_iterations)
    lti = LTIModel.load(ctx.inp(cfg.paths.linear_model))
    models = load_pair(
        ctx.inp(cfg.optim.results.ann), history=cfg.model.history, rate_hz=float(cfg.plant.input_rate_hz)
    )
    keys = [(v, float(a), s) for v in variants for a in ab.a_max for s in ab.shapes]
    jobs = [(contours[s], OmegaConf.merge(variants[v], {"a_max_m_s2": a})) for v, a, s in keys]
    # a variant whose stage 1 did not converge has no answer to refine or run: no stage 2, no twin
    results = optimise_many(jobs, lti, models, cfg.plant, cfg.workers, refine_failed=False)
    twin = StageTwin(cfg.plant)
    rows = case_rows(
        keys, results, contours, lambda inputs: twin.run(inputs, np.random.default_rng(cfg.optim.results.seed))
    )
    summary = summarise(rows, list(variants), ab.a_max)
    lines = verdict(summary)
    for r in rows:
        print(
            f"{r['variant']} {r['shape']} a_max {r['a_max_m_s2']:g}: T {r['T_s']:.3f} s, twin L2 {r['twin_L2_um']:.1f} um, "
            f"{r['solve_s']:.1f} s; {r['stage1_status']}; {r['stage2_status']}"
        )
    tables = ctx.out(cfg.paths.tables_dir)
    text = render(
        "ablation.md.j2",
        shapes=ab.shapes,
        variants={v: settings_text(c) for v, c in ab.variants.items()},
        summary=summary,
        verdict=lines,
    )
    write_text(tables / "ablation.md", text)
    write_csv(tables / "ablation.csv", rows)
    metrics = {"summary": summary, "verdict": lines}
    write_json(ctx.out(cfg.paths.metrics_dir) / "ablation.json", metrics)
    with stage_run(cfg, ctx) as log:
        log.metrics(
            {
                f"{r['variant']}/a_max_{r['a_max']:g}/L2_um": r["twin L2 µm"]
                for r in summary
                if not np.isnan(r["twin L2 µm"])
            }
        )
        log.artifact(tables / "ablation.md")
    for ln in lines:
        print(ln)
    return metrics
