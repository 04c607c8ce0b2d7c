"""``python stages/export_inputs.py experiments.set=<set>``: an input set as CSV for your machine.

Writes ``<paths.exports_dir>/<set>.csv`` (traj_id, sample, t_s, r_x_m, r_y_m at the input rate) and
``<set>.json`` beside it (the rate, the workspace and limits each trajectory was checked against,
their peaks): :func:`ddtp.machine.export_inputs`.  Play the file on your machine, log
it, and ``experiments.source=machine`` reads the log back (README "Your own machine").
"""

from __future__ import annotations

from typing import Any

from ddtp.cli import StageContext
from ddtp.config.schema import Config
from ddtp.errors import DataError, PlantLimitError
from ddtp.experiments.dataset import TrajectorySet
from ddtp.machine import export_inputs
from ddtp.plant.limits import InputGuard


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    name = cfg.experiments.set
    path = ctx.inp(cfg.paths.inputs_dir) / f"{name}.parquet"
    inputs = TrajectorySet.read(path)
    out = ctx.out(cfg.paths.exports_dir) / f"{name}.csv"
    guard = InputGuard(cfg.plant.workspace, cfg.plant.limits)
    try:
        summary = export_inputs(inputs, out, guard, cfg.plant.input_rate_hz, name)
    except PlantLimitError as exc:
        raise DataError(path, str(exc)) from exc
    print(f"export_inputs[{name}]: {summary['trajectories']} trajectories -> {out} (and its limits, .json)")
    return summary
