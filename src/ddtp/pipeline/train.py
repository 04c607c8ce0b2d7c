"""Stage ``train``: one causal ANN (2.4) per axis on the logged experiments (Sec. 2.3).

Trains on the ``train`` split of the log sets in ``train.datasets``, validates on their
``validation`` split, and writes one checkpoint per axis to
``<ann_dir>/<model.name>_gen<generation>/``, and its per-epoch validation curve to the metrics
file (the ``model_accuracy`` stage draws it, so a figure change does not retrain).  With ``train.init_from`` set to a previous
generation's folder, training continues from its weights for ``train.continue_epochs`` (the
retraining cycle 1 -> 2 -> 3), and the metrics also hold the prediction sigma of the starting
model on the newest log set (the inputs it optimised, which it has not seen) and of the new one
on that set's validation split.  ``train.repeat`` makes each training trajectory of a named log
set count several times (the optimised sets are small beside gen1's random motion).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import torch

from ddtp.cli import StageContext
from ddtp.config.schema import Config
from ddtp.errors import ConfigError, DataError
from ddtp.experiments.dataset import TrajectorySet
from ddtp.io import write_json
from ddtp.model.ann import AxisANN, ModelSpec, count_weights, load_pair, select_device
from ddtp.model.train import CLOCK_KEYS, AxisJob, describe, prediction_errors, train_axes
from ddtp.tracking import stage_run

AXES = ("x", "y")


def checkpoint_dir(cfg: Config, generation: int | None = None) -> str:
    """``<ann_dir>/<name>_gen<k>`` relative to the project root."""
    k = cfg.train.generation if generation is None else generation
    return f"{cfg.paths.ann_dir}/{cfg.model.name}_gen{k}"


def model_spec(cfg: Config, axis: str) -> ModelSpec:
    m = cfg.model
    return ModelSpec(m.name, axis, m.history, list(m.hidden), m.negative_slope, float(m.rate_hz), cfg.train.generation)


def load_logs(cfg: Config, ctx: StageContext, names: list[str] | None = None) -> TrajectorySet:
    logs = TrajectorySet([])
    for name in cfg.train.datasets if names is None else names:
        path = ctx.inp(cfg.paths.logs_dir) / f"{name}.parquet"
        part = TrajectorySet.read(path, require_outputs=True)
        rates = {float(t.meta["rate_hz"]) for t in part}
        if rates != {float(cfg.model.rate_hz)}:
            raise DataError(path, f"logged at {sorted(rates)} Hz, model.rate_hz expects {cfg.model.rate_hz}")
        logs = logs.concat(part)
    return logs


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    unknown = sorted(set(cfg.train.repeat) - set(cfg.train.datasets))
    if unknown:
        raise ConfigError("train.repeat", f"names log sets not in train.datasets: {unknown}")
    logs = load_logs(cfg, ctx)
    train, val = logs.select(split="train"), logs.select(split="validation")
    for name, times in cfg.train.repeat.items():
        extra = load_logs(cfg, ctx, [name]).select(split="train")
        for _ in range(max(times, 1) - 1):
            train = train.concat(extra)
    if len(train) == 0 or len(val) == 0:
        raise DataError(
            ctx.inp(cfg.paths.logs_dir), "the training data need trajectories in both the train and validation splits"
        )
    init: dict[str, AxisANN | None] = {ax: None for ax in AXES}
    if cfg.train.init_from:
        m = cfg.model
        pair = load_pair(
            ctx.inp(cfg.train.init_from), history=m.history, rate_hz=float(m.rate_hz), hidden=list(m.hidden)
        )
        init = dict(zip(AXES, pair))
    device = select_device(cfg.train.device)
    tcfg = cfg.train
    if cfg.train.init_from:
        tcfg = dataclasses.replace(
            cfg.train, epochs=cfg.train.continue_epochs, learning_rate=cfg.train.continue_learning_rate
        )
    out_dir = ctx.out(checkpoint_dir(cfg))
    summary: dict[str, Any] = {"device": str(device), "train_trajectories": len(train), "val_trajectories": len(val)}
    with stage_run(cfg, ctx, {"model": cfg.model.name, "generation": str(cfg.train.generation)}) as log:
        jobs = [
            AxisJob(
                model_spec(cfg, ax),
                [t.r[:, k] for t in train],
                [t.gamma[:, k] for t in train],  # type: ignore[index]
                [t.r[:, k] for t in val],
                [t.gamma[:, k] for t in val],
                init=init[ax],
            )  # type: ignore[index]
            for k, ax in enumerate(AXES)
        ]

        def on_epoch(ax: str, epoch: int, m: dict[str, float]) -> None:
            log.metrics({f"{ax}_{key}": v for key, v in m.items()}, step=epoch)

        results = dict(zip(AXES, train_axes(jobs, tcfg, device, on_epoch=on_epoch, workers=cfg.workers)))
        for ax, res in results.items():
            summary[ax] = {
                **describe(res),
                "weights": count_weights(res.model.net),
                "val_sigma_um_per_epoch": [e["val_sigma_um"] for e in res.epochs],
            }
        if cfg.train.init_from:
            summary["newest_set"] = newest = cfg.train.datasets[-1]
            new = load_logs(cfg, ctx, [newest])
            for k, ax in enumerate(AXES):
                before = init[ax]
                assert before is not None
                summary[ax]["sigma_start_model_on_newest_um"] = _sigma_um(before, new, k)
                summary[ax]["sigma_on_newest_validation_um"] = _sigma_um(
                    results[ax].model, new.select(split="validation"), k
                )
        for ax, res in results.items():
            # the checkpoint keeps how training went, not how fast: a rerun writes the same bytes, so
            # the stages below it are skipped (ddtp.repro, dvc repro)
            training = {k: v for k, v in summary[ax].items() if k not in CLOCK_KEYS}
            res.model.to(torch.device("cpu")).save(out_dir / f"{ax}.pt", extra={"training": training})
        metrics_file = ctx.out(cfg.paths.metrics_dir) / f"train_{cfg.model.name}_gen{cfg.train.generation}.json"
        write_json(metrics_file, summary)
        log.metrics({f"{ax}_{key}": v for ax in AXES for key, v in summary[ax].items() if isinstance(v, int | float)})
        log.artifact(metrics_file)
        for ax in AXES:
            log.artifact(out_dir / f"{ax}.pt", "model")
    print(
        f"train[{cfg.model.name} gen{cfg.train.generation}]: validation sigma x {summary['x']['best_val_sigma_um']:.2f} "
        f"y {summary['y']['best_val_sigma_um']:.2f} um; {summary['x']['samples_per_s']:.0f} samples/s, "
        f"{summary['x']['epoch_s']:.1f} s/epoch on {device} -> {Path(checkpoint_dir(cfg))}"
    )
    return summary


def _sigma_um(model: AxisANN, logs: TrajectorySet, axis: int) -> float:
    """Standard deviation of the prediction error on ``logs`` (one axis), um; NaN if empty."""
    if len(logs) == 0:
        return float("nan")
    model.to(torch.device("cpu"))
    err = prediction_errors(model, [t.r[:, axis] for t in logs], [t.gamma[:, axis] for t in logs])  # type: ignore[index]
    return float(np.std(err) * 1e6)
