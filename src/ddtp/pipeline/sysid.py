"""Stage ``sysid``: the 4-state LTI model (2.3) by N4SID on the random trajectories (Sec. 2.3).

    z' = A z + B r,   gamma = C z + D r          (2.3), r, gamma in R^2, z in R^4

Reads the random trajectories of ``sysid.dataset``; :func:`ddtp.sysid.identify.identify` fits on
the train split (the first ``sysid.max_points`` samples; D estimated or zero, ``sysid.feedthrough``,
the other choice fitted for comparison) and scores on the validation split.  Writes the model,
``reports/sysid.md``, the singular-value figure and ``sysid.json``.
"""

from __future__ import annotations

from typing import Any

from ddtp.cli import StageContext
from ddtp.config.schema import Config
from ddtp.errors import DataError
from ddtp.experiments.dataset import TrajectorySet
from ddtp.io import write_text
from ddtp.plotting.chapter2 import fig_singular_values
from ddtp.reports import render
from ddtp.sysid.identify import direct_term_rows, fit_rows, identify, run_metrics, singular_value_rows
from ddtp.tracking import publish

FIGURE = "sysid_singular_values.png"


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    s, rate = cfg.sysid, cfg.plant.log_rate_hz
    path = ctx.inp(cfg.paths.logs_dir) / f"{s.dataset}.parquet"
    logs = TrajectorySet.read(path, require_outputs=True).select(source="random")
    train, val = logs.select(split="train"), logs.select(split="validation")
    if len(train) == 0 or len(val) == 0:
        raise DataError(path, "needs random trajectories in both the train and validation splits")
    train = train.first_samples(s.max_points)
    found = identify(train, val, s.order, s.block_rows, s.focus, rate, s.feedthrough, s.max_order_shown)
    metrics, model_file = found.metrics, ctx.out(cfg.paths.linear_model)
    found.model.save(model_file)
    shown = found.estimator.singular_values_[: s.max_order_shown]
    fig = ctx.out(cfg.paths.figures_dir) / FIGURE
    fig_singular_values(shown, s.order, fig)
    md = ctx.out(cfg.paths.reports_dir) / "sysid.md"
    text = render(
        "sysid.md.j2",
        order=s.order,
        block_rows=s.block_rows,
        focus=s.focus,
        rate_hz=rate,
        m=metrics,
        figure=FIGURE,
        singular_value_rows=singular_value_rows(shown),
        fit_rows=fit_rows(metrics),
        direct_term_rows=direct_term_rows(metrics["direct_term"], s.feedthrough),
    )
    write_text(md, text)
    publish(cfg, ctx, metrics, artifacts={"figures": fig, None: md, "model": model_file}, logged=run_metrics(metrics))
    sigma = metrics["val_sigma_um"]
    print(f"sysid: order {s.order}, validation sigma x {sigma[0]:.1f} y {sigma[1]:.1f} um -> {cfg.paths.linear_model}")
    return metrics
