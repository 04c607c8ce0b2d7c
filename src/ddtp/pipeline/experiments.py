"""Stage ``experiments``: run an input set on the stage twin and log inputs and outputs."""

from __future__ import annotations

import time
import warnings
from typing import Any

import numpy as np

from ddtp.cli import StageContext
from ddtp.config.schema import Config
from ddtp.errors import ConfigError, DataError, PlantLimitError
from ddtp.experiments.dataset import TrajectorySet
from ddtp.io import write_json
from ddtp.plant import StageTwin
from ddtp.plotting.chapter2 import fig_training_sample
from ddtp.tracking import stage_run


def run_on_twin(inputs: TrajectorySet, cfg: Config, progress: bool = False) -> tuple[TrajectorySet, float]:
    """Outputs of every input on the twin (seeded), and the wall time in seconds."""
    twin = StageTwin(cfg.plant)
    names = [f"trajectory {k} ({t.meta['shape']})" for k, t in enumerate(inputs)]
    t0 = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        outputs = twin.run(
            [t.r for t in inputs],
            np.random.default_rng(cfg.experiments.seed),
            batch_size=cfg.experiments.batch_size,
            progress=progress,
            names=names,
        )
    for w in caught:
        print(f"warning: {w.message}")
    logs = inputs.with_outputs(outputs).assign_split(cfg.experiments.validation_fraction, cfg.experiments.seed)
    return logs, time.perf_counter() - t0


def pick_sample(logs: TrajectorySet, count: int) -> list[Any]:
    """A Fig. 2.5-style sample: mostly random trajectories and one spiral."""
    rand = [t for t in logs if t.meta["source"] == "random"]
    spirals = [t for t in logs if t.meta["shape"].startswith("spiral")]
    regular = [t for t in logs if t.meta["source"] == "regular"]
    picked = rand[: max(count - 1, 0)]
    picked += spirals[:1] or regular[:1]
    return picked[:count]


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    name = cfg.experiments.set
    if cfg.plant.log_rate_hz != cfg.plant.input_rate_hz:
        raise ConfigError(
            "plant.log_rate_hz",
            f"the logged dataset pairs r and gamma sample by sample: must equal "
            f"plant.input_rate_hz ({cfg.plant.input_rate_hz}) here, got {cfg.plant.log_rate_hz} "
            "(higher rates are for StageTwin used directly)",
        )
    path = ctx.inp(cfg.paths.inputs_dir) / f"{name}.parquet"
    inputs = TrajectorySet.read(path)
    try:
        logs, wall = run_on_twin(inputs, cfg, progress=True)
    except PlantLimitError as exc:
        raise DataError(path, str(exc)) from exc
    seconds = logs.total_samples / cfg.plant.input_rate_hz
    metrics = {
        "trajectories": len(logs),
        "simulated_s": seconds,
        "wall_s": wall,
        "twin_speed_traj_s_per_s": seconds / wall,
        "batch_size": cfg.experiments.batch_size,
    }
    out = ctx.out(cfg.paths.logs_dir) / f"{name}.parquet"
    logs.write(out)
    fig = ctx.out(cfg.paths.figures_dir) / f"fig_2_5_training_data_{name}.png"
    w = cfg.plant.workspace
    fig_training_sample(
        pick_sample(logs, cfg.experiments.sample_figure_count), (w.x_min_m, w.x_max_m, w.y_min_m, w.y_max_m), fig
    )
    metrics_file = ctx.out(cfg.paths.metrics_dir) / f"experiments_{name}.json"
    write_json(metrics_file, metrics)
    with stage_run(cfg, ctx, {"input_set": name}) as log:
        log.metrics(metrics)
        log.artifact(fig, "figures")
        log.artifact(metrics_file)
    print(
        f"experiments[{name}]: {len(logs)} trajectories, {seconds:.0f} s simulated in {wall:.1f} s "
        f"({seconds / wall:.0f} trajectory-s per s) -> {out.relative_to(ctx.out_root)}"
    )
    return metrics
