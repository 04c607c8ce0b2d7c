"""Command ``optimise_contour``: the two-stage method on a user's own part, in one command.

    python stages/optimise_contour.py contour.path=part.csv [optim.a_max_m_s2=2] [contour.units=mm]

Reads the part (:func:`ddtp.geometry.user_contour.load_part`), runs stages 1 and 2
(:mod:`ddtp.optim.two_stage`) and writes under ``<contour.output_dir>/<name>/`` ``reference.csv``
(the input r at the input rate with the held tail, the predicted output and its deviation) and
``summary.json`` (:func:`ddtp.optim.evaluation.part_summary`; with ``contour.run_on_twin``, the
norms (2.11) on the twin against the constant-speed baseline).  Everything is checked before
anything is written; an unconverged solve is reported on stderr, its reference still written.
"""

from __future__ import annotations

import sys
from typing import Any

import numpy as np

from ddtp.cli import StageContext, config_keys
from ddtp.config.schema import Config
from ddtp.errors import ConfigError
from ddtp.geometry.user_contour import load_part
from ddtp.io import write_json
from ddtp.model.ann import load_pair
from ddtp.optim.evaluation import part_metrics, part_summary, twin_against_baseline
from ddtp.optim.two_stage import check_limits, optimise, predicted_output, workspace_of, write_reference
from ddtp.plant import StageTwin
from ddtp.sysid import LTIModel
from ddtp.tracking import publish


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    c = cfg.contour
    if not c.path:
        raise ConfigError("contour.path", "name the part's contour file: contour.path=part.csv (or .svg)")
    check_limits(cfg.optim, cfg.plant)
    part, box = ctx.inp(c.path), workspace_of(cfg.plant)
    with config_keys(centre_m="contour.centre_m"):
        contour = load_part(part, box, units=c.units, closed=c.closed, margin_m=c.margin_m, centre_m=c.centre_m)
    lti = LTIModel.load(ctx.inp(c.linear_model))
    rate = float(cfg.plant.input_rate_hz)
    models = load_pair(ctx.inp(c.ann), history=cfg.model.history, rate_hz=rate) if c.ann else None
    res = optimise(contour, lti, models, cfg.optim, cfg.plant)
    gamma = predicted_output(res.r_m, res.rate_hz, models, lti)
    summary = part_summary(res, gamma, cfg.optim, c.ann or "linear (stage 1 only)")
    if c.run_on_twin:
        summary.update(twin_against_baseline(res, StageTwin(cfg.plant), np.random.default_rng(c.seed)))
        if "baseline_refused" in summary:
            print(f"warning: no twin baseline to compare with: {summary['baseline_refused']}", file=sys.stderr)
    out_dir = ctx.out(c.output_dir) / contour.name
    out_dir.mkdir(parents=True, exist_ok=True)
    write_reference(out_dir / "reference.csv", res, gamma)
    write_json(out_dir / "summary.json", summary)
    files = [out_dir / "reference.csv", out_dir / "summary.json"]
    publish(cfg, ctx, artifacts={None: files}, logged=part_metrics(summary), tags={"contour": contour.name})
    l2 = summary["predicted_um"]["L2_um"]
    print(f"{contour.name}: T = {res.duration_s:.3f} s, predicted L2 {l2:.1f} um; wrote {files[0]}")
    if not res.success:
        stage2 = f"; stage 2 {res.stage2.status} ({res.stage2.message})" if res.stage2 else ""
        print(f"warning: the solve did not converge: stage 1 {res.stage1.status}{stage2}", file=sys.stderr)
    return summary
