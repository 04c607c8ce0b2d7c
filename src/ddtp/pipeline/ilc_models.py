"""Stage ``ilc_models``: Table 3.1 (the three models and their sigma) and Fig. 3.10 (NL1's staircase).

Table 3.1: sigma of each model's prediction error e = gamma - gamma_hat on twin data whose
inputs were designed with accelerations up to ``ilc.table_3_1.max_acceleration_m_s2`` (the
validation split of the logs ``ilc.table_3_1.logs``: held out from every model's fit), both
axes pooled, beside the thesis's 236.4 / 16.50 / 11.27 um.  LM predicts through the lifted
matrix G of :class:`ddtp.ilc.LiftedLinearGradient` (y = u(0) + G (u - u(0))), so the table also
checks the lifted form the ILC uses against the twin.

Fig. 3.10: NL1's x output for the linear input u = {l, 2l, ..., 80l} (its 80-sample window),
l in [l0, l0 (1 + 5e-6)], minus the least-squares line through those outputs, for the three
families of :func:`ddtp.ilc.analysis.staircase_families` (``ilc.staircase``).  The thesis (l0 =
1 m) reads its staircase as the piecewise-linear LeakyReLU network's kinks; which explanation
holds for the thesis's network we cannot tell.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ddtp.cli import StageContext, config_group
from ddtp.config.schema import Config
from ddtp.errors import DataError
from ddtp.experiments.dataset import TrajectorySet
from ddtp.ilc import LiftedLinearGradient
from ddtp.ilc.analysis import designed_within, staircase_families, table_3_1, table_3_1_cells
from ddtp.ilc.gradients import from_spec
from ddtp.io import write_csv, write_json, write_text
from ddtp.model.ann import load_pair
from ddtp.plotting.chapter3 import fig_staircase
from ddtp.reports import load_thesis_results, render, table_metrics
from ddtp.tracking import stage_run

TABLE = "table_3_1"


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    ic = cfg.ilc
    rate = float(cfg.plant.input_rate_hz)
    thesis = {r["model"]: r for r in load_thesis_results(ctx.inp(cfg.paths.thesis_results))["table_3_1"]["rows"]}
    trajs = []
    for name in ic.table_3_1.logs:
        logs = TrajectorySet.read(ctx.inp(cfg.paths.logs_dir) / f"{name}.parquet", require_outputs=True)
        trajs += designed_within(logs.select(split="validation"), ic.table_3_1.max_acceleration_m_s2, rate)
    if not trajs:
        raise DataError(
            ctx.inp(cfg.paths.logs_dir),
            f"no validation trajectory of {ic.table_3_1.logs} was designed with "
            f"accelerations up to {ic.table_3_1.max_acceleration_m_s2} m/s^2 (ilc.table_3_1)",
        )
    with config_group("ilc.gradients.lm"):
        lm_ilc = from_spec(ic.gradients["lm"], rate, ctx.root)  # the truncated one the campaigns use
    with config_group("ilc.gradients.nl1"):
        nl1 = from_spec(ic.gradients["nl1"], rate, ctx.root).models
    nl2 = load_pair(ctx.inp(ic.processes["nl2"].model or ""), rate_hz=rate)
    lm = LiftedLinearGradient(lm_ilc.lti, rate)  # every Markov parameter
    table = table_3_1(trajs, lm.predict_lifted, lm_ilc.predict_lifted, nl1, nl2, rate, thesis)
    rows = table.rows
    sc = ic.staircase
    stairs = staircase_families(nl1[0], sc.l0_m, sc.l0_in_range_m, sc.relative_range, sc.points)
    fig = ctx.out(cfg.paths.figures_dir) / "fig_3_10_nl1_staircase.png"
    fig_staircase(stairs.relative, stairs.curves, fig)
    tables = ctx.out(cfg.paths.tables_dir)
    write_csv(tables / f"{TABLE}.csv", rows, float_format="%.3f")
    text = render(
        "table_3_1.md.j2",
        profile=cfg.profile_name,
        trajectories=table.trajectories,
        samples=table.samples,
        logs=ic.table_3_1.logs,
        max_acceleration_m_s2=ic.table_3_1.max_acceleration_m_s2,
        rtol=lm_ilc.rtol,
        sigma_truncated_um=table.truncated_sigma_um,
        rows=table_3_1_cells(rows),
        relative_range=sc.relative_range,
        points=sc.points,
        spacing_um=np.spacing(np.float32(80.0)) * 1e6,
        families=stairs.cells(),
    )
    write_text(tables / f"{TABLE}.md", text)
    metrics = {
        "rows": rows,
        "lm_truncated_sigma_um": table.truncated_sigma_um,
        "trajectories": table.trajectories,
        "samples": table.samples,
        "staircase_steps": stairs.steps,
        "staircase_span_um": stairs.spans_um,
    }
    mpath = ctx.out(cfg.paths.metrics_dir) / "ilc_models.json"
    write_json(mpath, metrics)
    with stage_run(cfg, ctx) as log:
        log.metrics({f"sigma_{r['model']}_um": r["sigma_um"] for r in rows})
        log.metrics(table_metrics("table_3_1", rows, ["model"]))  # every cell
        log.artifact(tables / f"{TABLE}.md", "tables")
        log.artifact(fig, "figures")
        log.artifact(mpath)
    print(
        "table 3.1: "
        + ", ".join(f"{r['model']} {r['sigma_um']:.2f} um (thesis {r['thesis_sigma_um']:g})" for r in rows)
        + f"; staircase steps {stairs.steps}, spans {stairs.spans_um} um"
    )
    return metrics
