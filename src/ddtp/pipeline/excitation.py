"""Stage ``excitation``: generation-1 inputs, random motion and regular shapes (Sec. 2.3)."""

from __future__ import annotations

from typing import Any

from ddtp.cli import StageContext
from ddtp.config.schema import Config
from ddtp.excitation.generate import excitation_summary, generate_excitation
from ddtp.geometry.store import load_contours
from ddtp.io import write_json
from ddtp.tracking import stage_run

SET_NAME = "gen1"


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    shapes = list(load_contours(ctx.inp(cfg.paths.geometry), kind="training").values())
    inputs = generate_excitation(cfg.excitation, cfg.plant, shapes, generation=1, progress=True)
    rate = cfg.plant.input_rate_hz
    metrics = excitation_summary(inputs, rate)
    out = ctx.out(cfg.paths.inputs_dir) / f"{SET_NAME}.parquet"
    inputs.write(out)
    metrics_file = ctx.out(cfg.paths.metrics_dir) / "excitation.json"
    write_json(metrics_file, metrics)
    with stage_run(cfg, ctx) as log:
        log.metrics(metrics)
        log.artifact(metrics_file)
    print(
        f"excitation: {metrics['trajectories']} inputs ({metrics['random']} random, {metrics['regular']} regular), "
        f"{metrics['duration_s']:.0f} s at {rate} Hz -> {out.relative_to(ctx.out_root)}"
    )
    return metrics
