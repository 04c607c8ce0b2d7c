"""Stage ``sysid``: the 4-state LTI model (2.3) by N4SID on the random trajectories (Sec. 2.3).

    z' = A z + B r,   gamma = C z + D r          (2.3), r, gamma in R^2, z in R^4

D estimated or fixed to zero (``sysid.feedthrough``); the other choice is fitted too and its
validation sigma reported beside, for comparison only (:func:`ddtp.sysid.identify.identify`).

Identified in discrete time at the logging rate from the random trajectories of the training
split (offset-free: each trajectory relative to its first input, the stage at rest there) and
returned in continuous time by the exact inverse of the zero-order hold.
"""

from __future__ import annotations

from typing import Any

from ddtp.cli import StageContext
from ddtp.config.schema import Config
from ddtp.errors import DataError
from ddtp.experiments.dataset import TrajectorySet
from ddtp.io import write_json, write_text
from ddtp.plotting.chapter2 import fig_singular_values
from ddtp.reports import render
from ddtp.sysid.identify import direct_term_rows, fit_rows, identify, singular_value_rows
from ddtp.tracking import stage_run

FIGURE = "sysid_singular_values.png"


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    s = cfg.sysid
    path = ctx.inp(cfg.paths.logs_dir) / f"{s.dataset}.parquet"
    logs = TrajectorySet.read(path, require_outputs=True).select(source="random")
    train, val = logs.select(split="train"), logs.select(split="validation")
    if len(train) == 0 or len(val) == 0:
        raise DataError(path, "needs random trajectories in both the train and validation splits")
    train = train.first_samples(s.max_points)
    found = identify(
        train, val, s.order, s.block_rows, s.focus, cfg.plant.log_rate_hz, s.feedthrough, s.max_order_shown
    )
    est, model, metrics = found.estimator, found.model, found.metrics
    model.save(ctx.out(cfg.paths.linear_model))
    shown = est.singular_values_[: s.max_order_shown]
    fig = ctx.out(cfg.paths.figures_dir) / FIGURE
    fig_singular_values(shown, s.order, fig)
    metrics_file = ctx.out(cfg.paths.metrics_dir) / "sysid.json"
    write_json(metrics_file, metrics)
    md = ctx.out(cfg.paths.reports_dir) / "sysid.md"
    text = render(
        "sysid.md.j2",
        order=s.order,
        block_rows=s.block_rows,
        focus=s.focus,
        rate_hz=cfg.plant.log_rate_hz,
        m=metrics,
        figure=FIGURE,
        singular_value_rows=singular_value_rows(shown),
        fit_rows=fit_rows(metrics),
        direct_term_rows=direct_term_rows(metrics["direct_term"], s.feedthrough),
    )
    write_text(md, text)
    with stage_run(cfg, ctx) as log:
        log.metrics(
            {"n4sid_s": metrics["n4sid_s"], "training_points": est.n_samples_, "stable": float(model.is_stable())}
        )
        log.metrics(
            {
                f"{k}_{ax}": metrics[k][i]
                for k in ("train_sigma_um", "val_sigma_um", "val_fit_percent")
                for i, ax in enumerate("xy")
            }
        )
        log.artifact(fig, "figures")
        log.artifact(md)
        log.artifact(metrics_file)
        log.artifact(ctx.out(cfg.paths.linear_model), "model")
    print(
        f"sysid: order {s.order} from {est.n_samples_} points in {metrics['n4sid_s']:.1f} s, "
        f"{'stable' if model.is_stable() else 'UNSTABLE'}; validation sigma x {metrics['val_sigma_um'][0]:.1f} "
        f"y {metrics['val_sigma_um'][1]:.1f} um, fit {metrics['val_fit_percent'][0]:.2f} / {metrics['val_fit_percent'][1]:.2f} %"
    )
    return metrics
