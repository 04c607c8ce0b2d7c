"""Stage ``model_accuracy``: Table 2.1 (first part), prediction error of the two models.

The prediction error e = gamma - gamma_hat per axis, mu and sigma in micrometres, of the linear
model (2.3) and the ANN (2.4) on their training and validation trajectories
(:func:`ddtp.model.accuracy.accuracy_table`), and on the letters u, r, c, h after optimisation at
a_max 1 and 3 (Table 2.2's ``optim.results.table_a_max``; the ``ch2_results`` traces, the ANN the
one that optimised them, ``optim.results.ann``), beside the thesis's values.  Writes
``table_2_1.{md,csv}``, Fig. 2.6's training curve and ``model_accuracy.json``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ddtp.cli import StageContext
from ddtp.config.schema import Config
from ddtp.experiments.dataset import TrajectorySet
from ddtp.io import read_json, write_csv, write_text
from ddtp.model.accuracy import accuracy_table, letters_after_optimisation
from ddtp.model.ann import load_pair
from ddtp.names import AXES, a_max_tag, checkpoint_name
from ddtp.plant.calibration import enforce, model_checks
from ddtp.plotting.chapter2 import fig_training_curves
from ddtp.report import table_2_1
from ddtp.reports import load_thesis_results, render, table_metrics
from ddtp.sysid import LTIModel
from ddtp.tracking import publish

TABLE = "table_2_1"


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    thesis = load_thesis_results(ctx.inp(cfg.paths.thesis_results))
    logs = TrajectorySet.read(ctx.inp(cfg.paths.logs_dir) / f"{cfg.sysid.dataset}.parquet", require_outputs=True)
    linear = LTIModel.load(ctx.inp(cfg.paths.linear_model))
    name = checkpoint_name(cfg.model.name, cfg.train.generation)
    ann = load_pair(ctx.inp(f"{cfg.paths.ann_dir}/{name}"), history=cfg.model.history, rate_hz=float(cfg.model.rate_hz))
    ours, counts = accuracy_table(linear, ann, logs, 1.0 / cfg.plant.log_rate_hz, cfg.sysid.max_points)
    for a in [float(a) for a in cfg.optim.results.table_a_max if float(a) in table_2_1.A_MAX_COLUMNS]:
        traces = np.load(ctx.inp(cfg.paths.results_dir) / f"{a_max_tag(a)}.npz")
        ann_opt = load_pair(ctx.inp(cfg.optim.results.ann), history=cfg.model.history, rate_hz=float(cfg.model.rate_hz))
        for m, stats in letters_after_optimisation(traces, linear, ann_opt, 1.0 / cfg.plant.input_rate_hz).items():
            ours[m][f"amax{int(a)}"] = stats
    ratio, rows = table_2_1.sigma_ratio(ours), table_2_1.rows(ours, thesis)
    training = read_json(ctx.inp(cfg.paths.metrics_dir) / f"train_{name}.json")
    fig = ctx.out(cfg.paths.figures_dir) / f"train_{name}.png"
    fig_training_curves({f"{ax}: validation σ": training[ax]["val_sigma_um_per_epoch"] for ax in AXES}, fig)
    md, csv = ctx.out(cfg.paths.tables_dir) / f"{TABLE}.md", ctx.out(cfg.paths.tables_dir) / f"{TABLE}.csv"
    write_csv(csv, rows, float_format="%.3f")
    checks = model_checks(*[ours[m]["validation"]["sigma_um"] for m in table_2_1.MODELS], cfg.plant.calibration)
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
    write_text(md, text)
    checked = {c.name: c.holds for c in checks}
    metrics = {**ours, "sigma_ratio_linear_over_ann": ratio, "calibration_checks": checked, **counts}
    logged = table_2_1.run_metrics(ours, ratio) | table_metrics(TABLE, rows, ["model", "axis"])  # every cell
    publish(cfg, ctx, metrics, artifacts={"tables": [md, csv], "figures": fig}, logged=logged)
    print(
        f"model_accuracy: linear sigma / ANN sigma x {ratio[0]:.1f}, y {ratio[1]:.1f} -> {md.relative_to(ctx.out_root)}"
    )
    enforce("model_accuracy", checks, cfg.plant.calibration.models_fail_on_miss)
    return metrics
