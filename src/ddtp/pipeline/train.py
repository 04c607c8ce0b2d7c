"""Stage ``train``: one causal ANN (2.4) per axis on the logged experiments (Sec. 2.3).

Reads the log sets ``train.datasets`` (each train trajectory of a set in ``train.repeat`` counted
that many times: :func:`ddtp.experiments.dataset.training_splits`), trains on their ``train`` split
and validates on their ``validation`` split (:func:`ddtp.model.train.train_axes`).  Writes
``<ann_dir>/<model.name>_gen<generation>/{x,y}.pt`` and the metrics file with the per-epoch
validation curve (``model_accuracy`` draws it).  With ``train.init_from`` set, training continues
from that generation's networks for ``train.continue_epochs`` (the retraining cycle 1 -> 2 -> 3),
and the metrics add :func:`ddtp.model.accuracy.retraining_sigmas` on the newest log set.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from ddtp.cli import StageContext, config_keys
from ddtp.config.schema import Config
from ddtp.experiments.dataset import read_log_sets, training_splits
from ddtp.io import write_json
from ddtp.model.accuracy import retraining_sigmas
from ddtp.model.ann import load_pair, select_device
from ddtp.model.train import axis_jobs, epoch_metrics, save_checkpoints, train_axes, training_summary
from ddtp.names import AXES, checkpoint_name
from ddtp.tracking import numeric_leaves, stage_run


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    t, m, logs_dir = cfg.train, cfg.model, ctx.inp(cfg.paths.logs_dir)
    with config_keys(repeat="train.repeat"):
        train, val = training_splits(logs_dir, t.datasets, m.rate_hz, t.repeat)
    start = None
    if t.init_from:
        start = load_pair(ctx.inp(t.init_from), history=m.history, rate_hz=float(m.rate_hz), hidden=list(m.hidden))
        t = dataclasses.replace(t, epochs=t.continue_epochs, learning_rate=t.continue_learning_rate)
    spec = m.spec("x", t.generation)
    device = select_device(t.device)
    name = checkpoint_name(m.name, t.generation)
    summary: dict[str, Any] = {"device": str(device), "train_trajectories": len(train), "val_trajectories": len(val)}
    with stage_run(cfg, ctx, {"model": m.name, "generation": str(t.generation)}) as log:
        jobs = axis_jobs(spec, train, val, start)
        results = train_axes(jobs, t, device, on_epoch=epoch_metrics(log.metrics), workers=cfg.workers)
        summary |= {ax: training_summary(res) for ax, res in zip(AXES, results)}
        if start is not None:
            summary["newest_set"] = t.datasets[-1]
            newest = read_log_sets(logs_dir, [t.datasets[-1]], m.rate_hz)
            for ax, sigmas in zip(AXES, retraining_sigmas(start, [r.model for r in results], newest)):
                summary[ax] |= sigmas
        models = {ax: res.model for ax, res in zip(AXES, results)}
        files = save_checkpoints(models, summary, ctx.out(f"{cfg.paths.ann_dir}/{name}"))
        metrics_file = ctx.out(cfg.paths.metrics_dir) / f"train_{name}.json"
        write_json(metrics_file, summary)
        log.metrics(numeric_leaves({ax: summary[ax] for ax in AXES}))
        log.artifact(metrics_file)
        for file in files:
            log.artifact(file, "model")
    sigma = [summary[ax]["best_val_sigma_um"] for ax in AXES]
    print(f"train[{name}]: validation sigma x {sigma[0]:.2f} y {sigma[1]:.2f} um -> {cfg.paths.ann_dir}/{name}")
    return summary
