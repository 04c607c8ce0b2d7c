"""Stage ``excitation``: generation-1 inputs, random motion and regular shapes (Sec. 2.3)."""

from __future__ import annotations

from typing import Any

from ddtp.cli import StageContext
from ddtp.config.schema import Config
from ddtp.excitation.generate import excitation_summary, generate_excitation
from ddtp.geometry.store import load_contours
from ddtp.tracking import publish

SET_NAME = "gen1"


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    shapes = list(load_contours(ctx.inp(cfg.paths.geometry), kind="training").values())
    inputs = generate_excitation(cfg.excitation, cfg.plant, shapes, generation=1, progress=True)
    metrics = excitation_summary(inputs, cfg.plant.input_rate_hz)
    out = ctx.out(cfg.paths.inputs_dir) / f"{SET_NAME}.parquet"
    inputs.write(out)
    publish(cfg, ctx, metrics)
    print(
        f"excitation: {metrics['trajectories']} inputs, {metrics['duration_s']:.0f} s -> {out.relative_to(ctx.out_root)}"
    )
    return metrics
