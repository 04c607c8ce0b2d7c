"""Stage ``ilc_models``: Table 3.1 (the three models and their sigma) and Fig. 3.10 (NL1's staircase).

Reads the twin logs ``ilc.table_3_1.logs``, the linear model and the networks NL1, NL2; writes
``<tables_dir>/table_3_1.md`` / ``.csv`` (sigma of each model's prediction error on the held-out
trajectories designed with accelerations up to ``ilc.table_3_1.max_acceleration_m_s2``, beside the
thesis's 236.4 / 16.50 / 11.27 um: :func:`ddtp.ilc.analysis.table_3_1`), ``fig_3_10_nl1_staircase.png``
(NL1 along the ramp families ``ilc.staircase``: :func:`ddtp.ilc.analysis.staircase_families`) and
``<metrics_dir>/ilc_models.json``.
"""

from __future__ import annotations

from typing import Any

from ddtp.cli import StageContext, config_group, config_keys
from ddtp.config.schema import Config
from ddtp.experiments.dataset import TrajectorySet
from ddtp.ilc import LiftedLinearGradient
from ddtp.ilc.analysis import held_out_within, staircase_families, table_3_1
from ddtp.ilc.gradients import from_specs
from ddtp.io import write_csv, write_text
from ddtp.model.ann import load_pair
from ddtp.plotting.chapter3 import fig_staircase
from ddtp.reports import load_thesis_results, render
from ddtp.tracking import publish


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    ic, tc, sc = cfg.ilc, cfg.ilc.table_3_1, cfg.ilc.staircase
    rate = float(cfg.plant.input_rate_hz)
    thesis = {r["model"]: r for r in load_thesis_results(ctx.inp(cfg.paths.thesis_results))["table_3_1"]["rows"]}
    logs = {n: TrajectorySet.read(ctx.inp(cfg.paths.logs_dir) / f"{n}.parquet", require_outputs=True) for n in tc.logs}
    with config_keys(max_acceleration_m_s2="ilc.table_3_1.max_acceleration_m_s2"):
        trajs = held_out_within(logs, tc.max_acceleration_m_s2, rate)
    with config_group("ilc.gradients"):
        grads = from_specs(ic.gradients, ["lm", "nl1"], rate, ctx.root)
    lm_ilc, nl1 = grads["lm"], grads["nl1"].models  # lm_ilc: the truncated LM the campaigns use
    nl2 = load_pair(ctx.inp(ic.processes["nl2"].model or ""), rate_hz=rate)
    lm = LiftedLinearGradient(lm_ilc.lti, rate)  # every Markov parameter
    table = table_3_1(trajs, lm.predict_lifted, lm_ilc.predict_lifted, nl1, nl2, rate, thesis)
    stairs = staircase_families(nl1[0], sc.l0_m, sc.l0_in_range_m, sc.relative_range, sc.points)
    fig = ctx.out(cfg.paths.figures_dir) / "fig_3_10_nl1_staircase.png"
    fig_staircase(stairs.relative, stairs.curves, fig)
    md, csv = ctx.out(cfg.paths.tables_dir) / "table_3_1.md", ctx.out(cfg.paths.tables_dir) / "table_3_1.csv"
    write_csv(csv, table.rows, float_format="%.3f")
    context = {"logs": tc.logs, "max_acceleration_m_s2": tc.max_acceleration_m_s2, "rtol": lm_ilc.rtol}
    write_text(
        md, render("table_3_1.md.j2", profile=cfg.profile_name, **context, **table.context(), **stairs.context())
    )
    metrics = table.metrics() | stairs.metrics()
    publish(cfg, ctx, metrics, artifacts={"tables": md, "figures": fig}, logged=table.logged())
    sigmas = ", ".join(f"{r['model']} {r['sigma_um']:.2f}" for r in table.rows)
    print(f"ilc_models: {md.name}, {fig.name}; sigma {sigmas} um")
    return metrics
