"""Stage ``retrain_inputs``: the inputs of generation k+1 in the retraining cycle (Sec. 2.3-2.4).

With the generation-k ANN (``retrain.generation`` = k+1), each regular training shape named in
``retrain.shapes`` is optimised at each ``retrain.a_max_m_s2`` by the two-stage method
(:func:`ddtp.optim.two_stage.optimise_many`); the optimised input (and, with
``retrain.include_stage1``, stage 1's input alone) becomes one trajectory of the input set
``<inputs_dir>/gen<k+1>.parquet`` (:func:`ddtp.optim.retrain.retraining_inputs`), which the
``experiments`` stage runs on the twin.

Writes ``<metrics_dir>/retrain_inputs_gen<k+1>.json``: per case the trajectory time, the solver
statuses and times, and the predicted deviation norms.  An unconverged solve is reported there
(its input is still a valid experiment: the twin checks the machine's limits).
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
from ddtp.io import write_json
from ddtp.model.ann import load_pair
from ddtp.optim.retrain import retraining_inputs
from ddtp.optim.two_stage import optimise_many
from ddtp.sysid import LTIModel
from ddtp.tracking import stage_run


def model_dir(cfg: Config, generation: int) -> str:
    return f"{cfg.paths.ann_dir}/{cfg.model.name}_gen{generation}"


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    rc = cfg.retrain
    k = rc.generation
    contours = load_contours(ctx.inp(cfg.paths.geometry), kind="training")
    missing = [s for s in rc.shapes if s not in contours]
    if missing:
        raise ConfigError("retrain.shapes", f"not training shapes of {cfg.paths.geometry}: {missing}")
    lti = LTIModel.load(ctx.inp(cfg.paths.linear_model))
    folder = ctx.inp(model_dir(cfg, k - 1))
    if not (folder / "x.pt").exists():
        raise DataError(folder, f"generation {k - 1}'s ANN is needed to make generation {k}'s inputs")
    rate = float(cfg.plant.input_rate_hz)
    models = load_pair(folder, history=cfg.model.history, rate_hz=rate)
    t_all = time.perf_counter()
    todo = [(name, float(a)) for name in rc.shapes for a in rc.a_max_m_s2]
    jobs = [(contours[name], dataclasses.replace(cfg.optim, a_max_m_s2=a)) for name, a in todo]
    results = optimise_many(jobs, lti, models, cfg.plant, cfg.workers)
    meta = {"generation": k, "seed": int(cfg.experiments.seed), "rate_hz": rate}
    trajectories, cases = retraining_inputs(todo, results, contours, rc.include_stage1, meta)
    for case, res in zip(cases, results):
        print(
            f"retrain gen{k}: {case['shape']} a_max {case['a_max_m_s2']:g}: T {res.duration_s:.3f} s, predicted L2 "
            f"{case['predicted_um']['L2_um']:.1f} um, {case['wall_s']:.1f} s; {res.stage1.status}; {res.stage2.status}",
            flush=True,
        )
    inputs = TrajectorySet(trajectories)
    out = ctx.out(cfg.paths.inputs_dir) / f"gen{k}.parquet"
    inputs.write(out)
    metrics = {
        "generation": k,
        "model": model_dir(cfg, k - 1),
        "trajectories": len(inputs),
        "duration_s": inputs.total_samples / rate,
        "wall_s": time.perf_counter() - t_all,
        "all_converged": all(c["success"] for c in cases),
        "cases": cases,
    }
    metrics_file = ctx.out(cfg.paths.metrics_dir) / f"retrain_inputs_gen{k}.json"
    write_json(metrics_file, metrics)
    with stage_run(cfg, ctx, {"generation": str(k)}) as log:
        log.metrics({"trajectories": len(inputs), "duration_s": metrics["duration_s"], "wall_s": metrics["wall_s"]})
        log.artifact(metrics_file)
    print(
        f"retrain_inputs gen{k}: {len(inputs)} inputs, {metrics['duration_s']:.1f} s, made in {metrics['wall_s']:.0f} s "
        f"-> {out.relative_to(ctx.out_root)}"
    )
    return metrics
