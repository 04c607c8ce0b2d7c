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
from ddtp.plant.calibration import Check, enforce, model_checks
from ddtp.plotting.chapter2 import fig_training_curves
from ddtp.reports import load_thesis_results, markdown_table, table_metrics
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


def build_rows(ours: dict[str, dict[str, dict[str, list[float]]]], thesis: dict[str, Any]) -> list[dict[str, Any]]:
    rows = []
    ref = {(r["model"], r["axis"]): r for r in thesis["table_2_1"]["rows"]}
    for model in ("linear", "nonlinear"):
        for k, ax in enumerate(AXES):
            t = ref[(model, ax)]
            rows.append(
                {
                    "model": model,
                    "axis": ax,
                    "train_mu": ours[model]["train"]["mu_um"][k],
                    "train_sigma": ours[model]["train"]["sigma_um"][k],
                    "val_mu": ours[model]["validation"]["mu_um"][k],
                    "val_sigma": ours[model]["validation"]["sigma_um"][k],
                    "thesis_train_val_mu": t["train_val_mu"],
                    "thesis_train_val_sigma": t["train_val_sigma"],
                    **{
                        f"amax{a}_{q}": (ours[model][f"amax{a}"][f"{q}_um"][k] if f"amax{a}" in ours[model] else None)
                        for a in (1, 3)
                        for q in ("mu", "sigma")
                    },
                    "thesis_amax1_mu": t["amax1_mu"],
                    "thesis_amax1_sigma": t["amax1_sigma"],
                    "thesis_amax3_mu": t["amax3_mu"],
                    "thesis_amax3_sigma": t["amax3_sigma"],
                }
            )
    return rows


def thesis_ratio(thesis: dict[str, Any]) -> list[float]:
    """The thesis's linear sigma (training set) over its ANN sigma (validation set), per axis."""
    ref = {(r["model"], r["axis"]): r["train_val_sigma"] for r in thesis["table_2_1"]["rows"]}
    return [ref[("linear", ax)] / ref[("nonlinear", ax)] for ax in AXES]


# Table 2.1's columns: the row key -> its header (the thesis's values beside ours)
COLUMNS = dict(model="model", axis="axis", train_mu="train μ", train_sigma="train σ", val_mu="validation μ")
COLUMNS |= dict(val_sigma="validation σ", thesis_train_val_mu="thesis μ", thesis_train_val_sigma="thesis σ")
for _a in (1, 3):
    COLUMNS |= {f"amax{_a}_mu": f"a_max {_a}: μ", f"amax{_a}_sigma": "σ"}
    COLUMNS |= {f"thesis_amax{_a}_mu": "thesis μ", f"thesis_amax{_a}_sigma": "σ"}


def markdown(
    rows: list[dict[str, Any]],
    ratio: list[float],
    cfg: Config,
    counts: dict[str, int],
    ref_ratio: list[float],
    checks: list[Check],
) -> str:
    lines = [
        "# Table 2.1: prediction error of the linear and non-linear models [µm]",
        "",
        f"Measured by the `model_accuracy` stage, profile `{cfg.profile_name}`: e = γ − γ̂ (twin output minus model",
        "prediction) per axis. *Train*: the data each model was fitted on (linear: the random trajectories of the",
        "train split; ANN: all train-split trajectories). *Validation*: the same held-out trajectories (20 %, split",
        "by trajectory) for both models. The thesis reports the linear model on its training set and the ANN on its",
        "validation set (its “train/val” column). The a_max columns: the letters u, r, c, h after optimisation at",
        f"that a_max (their optimised inputs and twin outputs, `ch2_results`), the ANN being `{cfg.optim.results.ann}`,",
        "the one that optimised them.",
        "",
        markdown_table(rows, COLUMNS, digits=1).rstrip("\n"),
        "",
        f"Validation data: {counts['val_trajectories']} trajectories, {counts['val_samples']} samples; ANN training data:",
        f"{counts['train_trajectories']} trajectories; linear model: {counts['linear_train_trajectories']} random trajectories.",
        "",
        f"Linear σ / ANN σ on the same validation data: x {ratio[0]:.1f}×, y {ratio[1]:.1f}× "
        f"(thesis, linear train vs ANN validation: x {ref_ratio[0]:.1f}×, y {ref_ratio[1]:.1f}×).",
        "",
        "The twin's calibration targets on the models (`plant.calibration`; the twin's own: `reports/twin_calibration.md`):",
        "",
        markdown_table([c.row() for c in checks], ["check", "target", "measured", "holds"]).rstrip("\n"),
        "",
    ]
    return "\n".join(lines)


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
    ratio = [
        ours["linear"]["validation"]["sigma_um"][k] / ours["nonlinear"]["validation"]["sigma_um"][k] for k in range(2)
    ]
    rows = build_rows(ours, thesis)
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
    write_text(tables / f"{TABLE}.md", markdown(rows, ratio, cfg, counts, thesis_ratio(thesis), checks))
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
        log.metrics(table_metrics("table_2_1", rows, ["model", "axis"]))  # every cell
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
