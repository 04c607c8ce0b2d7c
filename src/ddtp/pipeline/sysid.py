"""Stage ``sysid``: the 4-state LTI model (2.3) by N4SID on the random trajectories (Sec. 2.3).

    z' = A z + B r,   gamma = C z + D r          (2.3), r, gamma in R^2, z in R^4

D estimated or fixed to zero (``sysid.feedthrough``); the other choice is fitted too and its
validation sigma reported beside, for comparison only.

Identified in discrete time at the logging rate from the random trajectories of the training
split (offset-free: each trajectory relative to its first input, the stage at rest there) and
returned in continuous time by the exact inverse of the zero-order hold.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from ddtp.cli import StageContext
from ddtp.config.schema import Config
from ddtp.errors import DataError
from ddtp.experiments.dataset import TrajectorySet
from ddtp.io import write_json, write_text
from ddtp.model.accuracy import fit_percent, linear_errors
from ddtp.plotting.chapter2 import fig_singular_values
from ddtp.reports import markdown_table
from ddtp.sysid import N4SID, LTIModel
from ddtp.tracking import stage_run

FIGURE = "sysid_singular_values.png"


def report(metrics: dict[str, Any], singular_values: np.ndarray, cfg: Config) -> str:
    """``reports/sysid.md``: order choice, validation fit, stability."""
    sv = singular_values[: cfg.sysid.max_order_shown]
    rows = [{"k": k + 1, "singular value": float(v), "σ_k / σ_1": float(v / sv[0])} for k, v in enumerate(sv)]
    ax = ("x", "y")
    fit_rows = [
        {
            "axis": a,
            "train σ [µm]": metrics["train_sigma_um"][k],
            "validation μ [µm]": metrics["val_mu_um"][k],
            "validation σ [µm]": metrics["val_sigma_um"][k],
            "validation fit [%]": metrics["val_fit_percent"][k],
        }
        for k, a in enumerate(ax)
    ]
    return (
        "\n".join(
            [
                "# Linear model (2.3) by N4SID",
                "",
                f"Written by the `sysid` stage: order {cfg.sysid.order}, {cfg.sysid.block_rows} block rows, focus "
                f"`{cfg.sysid.focus}`, {metrics['training_points']} points of random trajectories (train split) at "
                f"{cfg.plant.log_rate_hz} Hz, identified in {metrics['n4sid_s']:.2f} s. Continuous-time poles at "
                + ", ".join(f"{p:.2f}" for p in metrics["poles_hz"])
                + f" Hz; {'stable' if metrics['stable'] else 'UNSTABLE'}.",
                "",
                "## Singular values (order choice)",
                "",
                markdown_table(rows, list(rows[0].keys()), digits=4),
                f"![singular values](figures/{FIGURE})",
                "",
                "## Simulation fit (from rest, offset-free)",
                "",
                "Validation: the random trajectories of the validation split. Fit = 100 (1 − ‖e‖ / ‖γ − mean γ‖).",
                "",
                markdown_table(fit_rows, list(fit_rows[0].keys()), digits=2),
                "## The direct term D",
                "",
                "`sysid.feedthrough`: D estimated, or D = 0 (strictly causal, MATLAB `n4sid`'s default); the other "
                "choice is fitted on the same data for comparison only.",
                "",
                markdown_table(
                    [
                        {
                            "D": "estimated" if v["feedthrough"] else "0",
                            "used": "yes" if v["feedthrough"] == cfg.sysid.feedthrough else "no",
                            "largest D_ij (abs)": v["max_abs_d"],
                            "validation σ x [µm]": v["val_sigma_um"][0],
                            "validation σ y [µm]": v["val_sigma_um"][1],
                        }
                        for v in metrics["direct_term"]
                    ],
                    ["D", "used", "largest D_ij (abs)", "validation σ x [µm]", "validation σ y [µm]"],
                    digits=3,
                ),
            ]
        )
        + "\n"
    )


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    path = ctx.inp(cfg.paths.logs_dir) / f"{cfg.sysid.dataset}.parquet"
    logs = TrajectorySet.read(path, require_outputs=True).select(source="random")
    train, val = logs.select(split="train"), logs.select(split="validation")
    if len(train) == 0 or len(val) == 0:
        raise DataError(path, "needs random trajectories in both the train and validation splits")
    train = train.first_samples(cfg.sysid.max_points)
    dt = 1.0 / cfg.plant.log_rate_hz
    t0 = time.perf_counter()
    est = N4SID(cfg.sysid.order, cfg.sysid.block_rows, cfg.sysid.focus, dt, cfg.sysid.feedthrough).fit(
        train.offset_free()
    )
    fit_s = time.perf_counter() - t0
    err_tr = linear_errors(LTIModel.from_discrete(est.model_), train, dt)
    err_va = linear_errors(LTIModel.from_discrete(est.model_), val, dt)
    other = N4SID(cfg.sysid.order, cfg.sysid.block_rows, cfg.sysid.focus, dt, not cfg.sysid.feedthrough).fit(
        train.offset_free()
    )
    direct_term = [
        {
            "feedthrough": e.feedthrough,
            "max_abs_d": float(np.abs(e.model_.D).max()),
            "val_sigma_um": [
                float(v * 1e6) for v in linear_errors(LTIModel.from_discrete(e.model_), val, dt).std(axis=0)
            ],
        }
        for e in sorted((est, other), key=lambda e: not e.feedthrough)
    ]
    info = {
        "method": f"N4SID (MOESP weighting, focus={cfg.sysid.focus}, "
        f"{'D estimated' if cfg.sysid.feedthrough else 'D = 0'}), block rows {cfg.sysid.block_rows}",
        "sample_rate_hz": cfg.plant.log_rate_hz,
        "training_points": est.n_samples_,
        "training_trajectories": len(train),
        "singular_values": est.singular_values_[: cfg.sysid.max_order_shown].tolist(),
        "discrete_stable": est.model_.is_stable(),
    }
    model = LTIModel.from_discrete(est.model_, info)
    metrics = {
        "n4sid_s": fit_s,
        "training_points": est.n_samples_,
        "points_per_s": est.n_samples_ / fit_s,
        "stable": model.is_stable(),
        "poles_hz": sorted(float(abs(p) / (2 * np.pi)) for p in model.poles()),
        "train_sigma_um": [float(s * 1e6) for s in err_tr.std(axis=0)],
        "val_sigma_um": [float(s * 1e6) for s in err_va.std(axis=0)],
        "val_mu_um": [float(s * 1e6) for s in err_va.mean(axis=0)],
        "val_fit_percent": fit_percent(err_va, val),
        "direct_term": direct_term,
    }
    model.save(ctx.out(cfg.paths.linear_model))
    fig = ctx.out(cfg.paths.figures_dir) / FIGURE
    fig_singular_values(est.singular_values_[: cfg.sysid.max_order_shown], cfg.sysid.order, fig)
    metrics_file = ctx.out(cfg.paths.metrics_dir) / "sysid.json"
    write_json(metrics_file, metrics)
    md = ctx.out(cfg.paths.reports_dir) / "sysid.md"
    write_text(md, report(metrics, est.singular_values_, cfg))
    with stage_run(cfg, ctx) as log:
        log.metrics({"n4sid_s": fit_s, "training_points": est.n_samples_, "stable": float(model.is_stable())})
        log.metrics(
            {
                f"{k}_{ax}": v[i]
                for k in ("train_sigma_um", "val_sigma_um", "val_fit_percent")
                for i, ax in enumerate("xy")
                for v in [metrics[k]]
            }
        )
        log.artifact(fig, "figures")
        log.artifact(md)
        log.artifact(metrics_file)
        log.artifact(ctx.out(cfg.paths.linear_model), "model")
    print(
        f"sysid: order {cfg.sysid.order} from {est.n_samples_} points in {fit_s:.1f} s, "
        f"{'stable' if model.is_stable() else 'UNSTABLE'}; validation sigma x {metrics['val_sigma_um'][0]:.1f} "
        f"y {metrics['val_sigma_um'][1]:.1f} um, fit {metrics['val_fit_percent'][0]:.2f} / {metrics['val_fit_percent'][1]:.2f} %"
    )
    return metrics
