"""Stage ``model_accuracy``: Table 2.1 (first part), prediction error of the two models.

The prediction error is e_i = gamma_i - gamma_hat_i (measured minus predicted output) per axis,
in micrometres; the table gives its mean mu and standard deviation sigma

- for the linear model (2.3) on its training data (random trajectories, train split) and on the
  validation trajectories,
- for the ANN (2.4) on its training and validation trajectories,

beside the thesis's values (Table 2.1: linear on its training set, ANN on its validation set).
The letters-after-optimisation columns (a_max 1 and 3, Table 2.2's ``optim.results.table_a_max``):
both models on the optimised inputs of the letters u, r, c, h and their outputs on the twin, from
the ``ch2_results`` traces; the ANN there is the one that optimised them (``optim.results.ann``,
generation 3 of the retraining cycle).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from ddtp.cli import StageContext
from ddtp.config.schema import Config
from ddtp.experiments.dataset import Trajectory, TrajectorySet
from ddtp.io import atomic_path, read_json, write_json, write_text
from ddtp.model.accuracy import ann_errors, error_stats, linear_errors
from ddtp.model.ann import load_pair
from ddtp.pipeline.train import AXES, checkpoint_dir
from ddtp.plant.calibration import enforce, model_checks
from ddtp.plotting.chapter2 import fig_training_curves
from ddtp.report import table_2_1
from ddtp.reports import load_thesis_results, render, table_metrics
from ddtp.sysid import LTIModel
from ddtp.tracking import stage_run

TABLE = "table_2_1"


LETTERS = ("letter_u", "letter_r", "letter_c", "letter_h")


def letters_after_optimisation(
    cfg: Config, ctx: StageContext, linear: LTIModel, a_max: float
) -> dict[str, dict[str, list[float]]]:
    """Prediction errors of both models on the letters' optimised inputs at ``a_max`` (twin outputs)."""
    from ddtp.names import a_max_tag as tag

    npz = np.load(ctx.inp(cfg.paths.results_dir) / f"{tag(a_max)}.npz")
    names = [n for n in LETTERS if f"{n}/optimised/r" in npz]
    logs = TrajectorySet(
        [Trajectory(npz[f"{n}/optimised/r"], {"shape": n}, npz[f"{n}/optimised/gamma"]) for n in names]
    )
    ann = load_pair(ctx.inp(cfg.optim.results.ann), history=cfg.model.history, rate_hz=float(cfg.model.rate_hz))
    return {
        "linear": error_stats(linear_errors(linear, logs, 1.0 / cfg.plant.input_rate_hz)),
        "nonlinear": error_stats(ann_errors(ann, logs)),
    }


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    thesis = load_thesis_results(ctx.inp(cfg.paths.thesis_results))
    path = ctx.inp(cfg.paths.logs_dir) / f"{cfg.sysid.dataset}.parquet"
    logs = TrajectorySet.read(path, require_outputs=True)
    linear = LTIModel.load(ctx.inp(cfg.paths.linear_model))
    ann = load_pair(ctx.inp(checkpoint_dir(cfg)), history=cfg.model.history, rate_hz=float(cfg.model.rate_hz))
    name = checkpoint_dir(cfg).rsplit("/", 1)[-1]
    training = read_json(ctx.inp(cfg.paths.metrics_dir) / f"train_{name}.json")
    dt = 1.0 / cfg.plant.log_rate_hz
    train, val = logs.select(split="train"), logs.select(split="validation")
    lin_train = train.select(source="random").first_samples(cfg.sysid.max_points)  # what sysid fitted on
    ours = {
        "linear": {
            "train": error_stats(linear_errors(linear, lin_train, dt)),
            "validation": error_stats(linear_errors(linear, val, dt)),
        },
        "nonlinear": {"train": error_stats(ann_errors(ann, train)), "validation": error_stats(ann_errors(ann, val))},
    }
    for a in cfg.optim.results.table_a_max:
        if float(a) in (1.0, 3.0):
            after = letters_after_optimisation(cfg, ctx, linear, float(a))
            for m in ours:
                ours[m][f"amax{int(a)}"] = after[m]
    ratio = table_2_1.sigma_ratio(ours)
    rows = table_2_1.rows(ours, thesis)
    counts = {
        "val_trajectories": len(val),
        "val_samples": val.total_samples,
        "train_trajectories": len(train),
        "linear_train_trajectories": len(lin_train),
    }
    fig = ctx.out(cfg.paths.figures_dir) / f"train_{name}.png"
    fig_training_curves({f"{ax}: validation σ": training[ax]["val_sigma_um_per_epoch"] for ax in AXES}, fig)
    tables = ctx.out(cfg.paths.tables_dir)
    with atomic_path(tables / f"{TABLE}.csv") as tmp:
        pd.DataFrame(rows).to_csv(tmp, index=False, float_format="%.3f")
    checks = model_checks(
        ours["linear"]["validation"]["sigma_um"], ours["nonlinear"]["validation"]["sigma_um"], cfg.plant.calibration
    )
    text = render(
        "table_2_1.md.j2",
        profile=cfg.profile_name,
        results_ann=cfg.optim.results.ann,
        rows=rows,
        columns=table_2_1.COLUMNS,
        counts=counts,
        ratio=ratio,
        thesis_ratio=table_2_1.thesis_ratio(thesis),
        checks=[c.row() for c in checks],
    )
    write_text(tables / f"{TABLE}.md", text)
    metrics = {
        **ours,
        "sigma_ratio_linear_over_ann": ratio,
        "calibration_checks": {c.name: c.holds for c in checks},
        **counts,
    }
    metrics_file = ctx.out(cfg.paths.metrics_dir) / "model_accuracy.json"
    write_json(metrics_file, metrics)
    with stage_run(cfg, ctx) as log:
        log.metrics(
            {
                f"{m}_{part}_{s}_{ax}": ours[m][part][s][k]
                for m in ours
                for part in ours[m]
                for s in ("mu_um", "sigma_um")
                for k, ax in enumerate(AXES)
            }
        )
        log.metrics({f"sigma_ratio_{ax}": ratio[k] for k, ax in enumerate(AXES)})
        log.metrics(table_metrics(TABLE, rows, ["model", "axis"]))  # every cell
        log.artifact(tables / f"{TABLE}.md", "tables")
        log.artifact(tables / f"{TABLE}.csv", "tables")
        log.artifact(fig, "figures")
        log.artifact(metrics_file)
    print(
        f"model_accuracy: validation sigma linear x {ours['linear']['validation']['sigma_um'][0]:.1f} y "
        f"{ours['linear']['validation']['sigma_um'][1]:.1f} um, ANN x {ours['nonlinear']['validation']['sigma_um'][0]:.2f} "
        f"y {ours['nonlinear']['validation']['sigma_um'][1]:.2f} um (ratio {ratio[0]:.1f}x / {ratio[1]:.1f}x)"
    )
    enforce("model_accuracy", checks, cfg.plant.calibration.models_fail_on_miss)
    return metrics
