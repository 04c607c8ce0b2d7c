"""Stage ``retrain_inputs``: the inputs of generation k+1 in the retraining cycle (Sec. 2.3-2.4).

With the generation-k ANN (``retrain.generation`` = k+1), each of ``retrain.shapes`` is optimised at
each ``retrain.a_max_m_s2`` (two-stage method); the inputs make ``<inputs_dir>/gen<k+1>.parquet``
(:func:`ddtp.optim.retrain.retraining_inputs`), for the ``experiments`` stage, and
``<metrics_dir>/retrain_inputs_gen<k+1>.json`` holds each case's time, statuses and predicted norms.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any

from ddtp.cli import StageContext
from ddtp.config.schema import Config
from ddtp.errors import ConfigError, DataError
from ddtp.experiments.dataset import TrajectorySet
from ddtp.geometry.store import load_contours
from ddtp.model.ann import load_pair
from ddtp.names import checkpoint_name
from ddtp.optim.retrain import retraining_inputs
from ddtp.optim.two_stage import optimise_many
from ddtp.sysid import LTIModel
from ddtp.tracking import publish


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    rc, k, rate = cfg.retrain, cfg.retrain.generation, float(cfg.plant.input_rate_hz)
    contours = load_contours(ctx.inp(cfg.paths.geometry), kind="training")
    missing = [s for s in rc.shapes if s not in contours]
    if missing:
        raise ConfigError("retrain.shapes", f"not training shapes of {cfg.paths.geometry}: {missing}")
    lti = LTIModel.load(ctx.inp(cfg.paths.linear_model))
    model = f"{cfg.paths.ann_dir}/{checkpoint_name(cfg.model.name, k - 1)}"
    if not (ctx.inp(model) / "x.pt").exists():
        raise DataError(ctx.inp(model), f"generation {k - 1}'s ANN is needed to make generation {k}'s inputs")
    models = load_pair(ctx.inp(model), history=cfg.model.history, rate_hz=rate)
    t_all = time.perf_counter()
    todo = [(name, float(a)) for name in rc.shapes for a in rc.a_max_m_s2]
    jobs = [(contours[name], dataclasses.replace(cfg.optim, a_max_m_s2=a)) for name, a in todo]
    results = optimise_many(jobs, lti, models, cfg.plant, cfg.workers)
    meta = {"generation": k, "seed": int(cfg.experiments.seed), "rate_hz": rate}
    trajectories, cases = retraining_inputs(todo, results, contours, rc.include_stage1, meta)
    inputs = TrajectorySet(trajectories)
    out = ctx.out(cfg.paths.inputs_dir) / f"gen{k}.parquet"
    inputs.write(out)
    metrics = {
        "generation": k,
        "model": model,
        "trajectories": len(inputs),
        "duration_s": inputs.total_samples / rate,
        "wall_s": time.perf_counter() - t_all,
        "all_converged": all(c["success"] for c in cases),
        "cases": cases,
    }
    logged = {key: metrics[key] for key in ("trajectories", "duration_s", "wall_s")}
    publish(cfg, ctx, metrics, name=f"retrain_inputs_gen{k}", logged=logged, tags={"generation": str(k)})
    print(
        f"retrain_inputs gen{k}: {len(inputs)} inputs, {metrics['duration_s']:.1f} s -> {out.relative_to(ctx.out_root)}"
    )
    return metrics
