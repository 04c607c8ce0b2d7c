"""Stage ``experiments``: an input set's logs, from the stage twin or from your machine.

``experiments.source: twin`` runs the set on the twin; ``machine`` reads the log your machine wrote
of it (``<paths.machine_dir>/<set>.csv`` or ``.parquet``, checked by
:func:`ddtp.machine.read_logs`; ``stages/export_inputs.py`` writes the set for it).
Either way the logs are written in the same format, so every later stage is the same.  The twin's
run is :func:`ddtp.plant.runs.run_on_twin`; Fig. 2.5's sample :func:`ddtp.plotting.chapter2.training_sample`.
"""

from __future__ import annotations

import os
from typing import Any

from ddtp.cli import StageContext
from ddtp.config.schema import Config
from ddtp.errors import ConfigError, DataError, PlantLimitError
from ddtp.experiments.dataset import TrajectorySet
from ddtp.io import write_json
from ddtp.machine import read_logs
from ddtp.plant.runs import run_on_twin
from ddtp.plotting.chapter2 import fig_training_sample, training_sample
from ddtp.tracking import stage_run


def machine_log_file(cfg: Config, ctx: StageContext) -> Any:
    """``<machine_dir>/<set>.csv`` or ``.parquet``, whichever is there (both: an error)."""
    name = cfg.experiments.set
    folder = ctx.inp(cfg.paths.machine_dir)
    found = [folder / f"{name}{suffix}" for suffix in (".csv", ".parquet") if (folder / f"{name}{suffix}").is_file()]
    if len(found) > 1:
        raise DataError(found[1], f"{found[0].name} is there too: keep one log of the set '{name}'")
    if not found:
        raise DataError(
            folder / f"{name}.csv",
            f"missing: experiments.source is machine, so the set's log comes from your machine. Export the set "
            f"(python stages/export_inputs.py experiments.set={name} writes {cfg.paths.exports_dir}/{name}.csv), "
            "play it and log it here as .csv or .parquet (README 'Your own machine')",
        )
    return found[0]


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    name = cfg.experiments.set
    path = ctx.inp(cfg.paths.inputs_dir) / f"{name}.parquet"
    if cfg.plant.log_rate_hz != cfg.plant.input_rate_hz:
        raise ConfigError(
            "plant.log_rate_hz",
            f"the logged dataset pairs r and gamma sample by sample: must equal "
            f"plant.input_rate_hz ({cfg.plant.input_rate_hz}) here, got {cfg.plant.log_rate_hz} "
            "(higher rates are for StageTwin used directly)",
        )
    if cfg.experiments.source == "machine":
        return from_machine(cfg, ctx, machine_log_file(cfg, ctx), TrajectorySet.read(path))
    inputs = TrajectorySet.read(path)
    e = cfg.experiments
    try:
        ran = run_on_twin(inputs, cfg.plant, e.seed, e.batch_size, e.validation_fraction, progress=True)
    except PlantLimitError as exc:
        raise DataError(path, str(exc)) from exc
    for message in ran.warnings:
        print(f"warning: {message}")
    logs, wall = ran.logs, ran.wall_s
    seconds = logs.total_samples / cfg.plant.input_rate_hz
    metrics = {
        "trajectories": len(logs),
        "simulated_s": seconds,
        "wall_s": wall,
        "twin_speed_traj_s_per_s": seconds / wall,
        "batch_size": cfg.experiments.batch_size,
    }
    out = write_logs(cfg, ctx, logs, metrics, "twin")
    print(
        f"experiments[{name}]: {len(logs)} trajectories, {seconds:.0f} s simulated in {wall:.1f} s "
        f"({seconds / wall:.0f} trajectory-s per s) -> {out.relative_to(ctx.out_root)}"
    )
    return metrics


def from_machine(cfg: Config, ctx: StageContext, src: Any, inputs: TrajectorySet) -> dict[str, Any]:
    """The set's log ``src`` from your machine, checked against the inputs it played."""
    name = cfg.experiments.set
    logs = read_logs(src, cfg.plant.input_rate_hz, cfg.experiments.machine, inputs)
    logs = logs.assign_split(cfg.experiments.validation_fraction, cfg.experiments.seed)
    metrics = {"trajectories": len(logs), "logged_s": logs.total_samples / cfg.plant.input_rate_hz}
    out = write_logs(cfg, ctx, logs, metrics, "machine", {"machine_log": os.path.relpath(src, ctx.root)})
    print(
        f"experiments[{name}]: {len(logs)} trajectories, {metrics['logged_s']:.0f} s from {src} -> {out.relative_to(ctx.out_root)}"
    )
    return metrics


def write_logs(
    cfg: Config,
    ctx: StageContext,
    logs: TrajectorySet,
    metrics: dict[str, Any],
    source: str,
    tags: dict[str, str] | None = None,
) -> Any:
    """The logs, Fig. 2.5's sample of them and the metrics, written and tracked."""
    name = cfg.experiments.set
    out = ctx.out(cfg.paths.logs_dir) / f"{name}.parquet"
    logs.write(out)
    fig = ctx.out(cfg.paths.figures_dir) / f"fig_2_5_training_data_{name}.png"
    w = cfg.plant.workspace
    fig_training_sample(
        training_sample(logs, cfg.experiments.sample_figure_count), (w.x_min_m, w.x_max_m, w.y_min_m, w.y_max_m), fig
    )
    metrics_file = ctx.out(cfg.paths.metrics_dir) / f"experiments_{name}.json"
    write_json(metrics_file, metrics)
    with stage_run(cfg, ctx, {"input_set": name, "source": source, **(tags or {})}) as log:
        log.metrics(metrics)
        log.artifact(fig, "figures")
        log.artifact(metrics_file)
    return out
