"""Stage ``experiments``: an input set's logs, from the stage twin or from your machine.

``experiments.source: twin`` runs the set on the twin (:func:`ddtp.plant.runs.run_on_twin`);
``machine`` reads the log your machine wrote of it (``<paths.machine_dir>/<set>.csv`` or
``.parquet``: :func:`ddtp.machine.find_log`, checked by :func:`ddtp.machine.read_logs`;
``stages/export_inputs.py`` writes the set for it).  Either way the logs are written in the same
format, so every later stage is the same, with Fig. 2.5's sample of them
(:func:`ddtp.plotting.chapter2.training_sample`) and ``experiments_<set>.json``.
"""

from __future__ import annotations

import os
from typing import Any

from ddtp.cli import StageContext
from ddtp.config.schema import Config
from ddtp.errors import ConfigError, DataError, PlantLimitError
from ddtp.experiments.dataset import TrajectorySet
from ddtp.machine import find_log, read_logs
from ddtp.plant.runs import run_on_twin
from ddtp.plotting.chapter2 import fig_training_sample, training_sample
from ddtp.tracking import publish


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    e, name, rate = cfg.experiments, cfg.experiments.set, cfg.plant.input_rate_hz
    path = ctx.inp(cfg.paths.inputs_dir) / f"{name}.parquet"
    if cfg.plant.log_rate_hz != rate:
        raise ConfigError(
            "plant.log_rate_hz",
            f"the logged dataset pairs r and gamma sample by sample: must equal "
            f"plant.input_rate_hz ({rate}) here, got {cfg.plant.log_rate_hz} "
            "(higher rates are for StageTwin used directly)",
        )
    tags = {"input_set": name, "source": e.source}
    if e.source == "machine":
        how = (
            f"experiments.source is machine, so it comes from your machine: export the set (python "
            f"stages/export_inputs.py experiments.set={name} writes {cfg.paths.exports_dir}/{name}.csv), play it "
            "and log it here as .csv or .parquet (README 'Your own machine')"
        )
        src = find_log(ctx.inp(cfg.paths.machine_dir), name, how)
        logs = read_logs(src, rate, e.machine, TrajectorySet.read(path)).assign_split(e.validation_fraction, e.seed)
        metrics: dict[str, Any] = {"trajectories": len(logs), "logged_s": logs.total_samples / rate}
        tags["machine_log"] = os.path.relpath(src, ctx.root)
    else:
        try:
            ran = run_on_twin(TrajectorySet.read(path), cfg.plant, e.seed, e.batch_size, e.validation_fraction, True)
        except PlantLimitError as exc:
            raise DataError(path, str(exc)) from exc
        for message in ran.warnings:
            print(f"warning: {message}")
        logs, seconds = ran.logs, ran.logs.total_samples / rate
        metrics = {"trajectories": len(logs), "simulated_s": seconds, "wall_s": ran.wall_s}
        metrics |= {"twin_speed_traj_s_per_s": seconds / ran.wall_s, "batch_size": e.batch_size}
    out = ctx.out(cfg.paths.logs_dir) / f"{name}.parquet"
    logs.write(out)
    fig = ctx.out(cfg.paths.figures_dir) / f"fig_2_5_training_data_{name}.png"
    w = cfg.plant.workspace
    fig_training_sample(training_sample(logs, e.sample_figure_count), (w.x_min_m, w.x_max_m, w.y_min_m, w.y_max_m), fig)
    publish(cfg, ctx, metrics, name=f"experiments_{name}", artifacts={"figures": fig}, tags=tags)
    print(f"experiments[{name}]: {len(logs)} trajectories ({e.source}) -> {out.relative_to(ctx.out_root)}")
    return metrics
