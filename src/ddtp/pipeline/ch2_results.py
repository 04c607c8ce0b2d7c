"""Stage ``ch2_results``: the experimental results of Sec. 2.5 at one a_max (Table 2.2's rows).

For every test shape (letters u, r, c, h and the airfoil): stage 1 -> stage 2 (2.8)-(2.10), then on
the stage twin the optimised input, stage 1's alone, the non-optimised baseline of the same duration
and the kinematic time-optimal traversal (:mod:`ddtp.optim.evaluation`), and the ANN's prediction
sigma on the optimised input, per axis (Fig. 2.6).  Writes ``<results_dir>/a_max_<a>.npz`` (the
traces, for the figures) and ``<metrics_dir>/ch2_results_a_max_<a>.json`` (norms, times, solver
statuses).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from ddtp.cli import StageContext
from ddtp.config.schema import Config
from ddtp.errors import DataError
from ddtp.geometry.store import load_contours
from ddtp.io import write_json, write_npz
from ddtp.model.ann import load_pair
from ddtp.names import a_max_tag as tag
from ddtp.optim.evaluation import all_improve, evaluate_case, evaluation_inputs
from ddtp.optim.two_stage import optimise_many
from ddtp.plant import StageTwin
from ddtp.sysid import LTIModel
from ddtp.tracking import stage_run


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    oc = cfg.optim
    contours = load_contours(ctx.inp(cfg.paths.geometry))
    missing = [s for s in oc.results.shapes if s not in contours]
    if missing:
        raise DataError(ctx.inp(cfg.paths.geometry), f"holds no contour named {missing} (optim.results.shapes)")
    lti = LTIModel.load(ctx.inp(cfg.paths.linear_model))
    models = load_pair(ctx.inp(oc.results.ann), history=cfg.model.history, rate_hz=float(cfg.plant.input_rate_hz))
    twin, rng = StageTwin(cfg.plant), np.random.default_rng(oc.results.seed)
    cases: dict[str, Any] = {}
    traces: dict[str, np.ndarray] = {}
    # the optimisations in parallel; then, shape by shape in order, the twin (one noise stream)
    t0 = time.perf_counter()
    results = optimise_many([(contours[name], oc) for name in oc.results.shapes], lti, models, cfg.plant, cfg.workers)
    wall_all = time.perf_counter() - t0
    for name, res in zip(oc.results.shapes, results):
        inputs, prof = evaluation_inputs(res, oc, cfg.plant)
        outs = twin.run(list(inputs.values()), rng, names=[f"{name} {k}" for k in inputs])
        case, shape_traces = evaluate_case(res, inputs, outs, prof, models)
        cases[name] = case
        traces.update({f"{name}/{k}": v for k, v in shape_traces.items()})
        tw = case["twin_um"]
        print(
            f"{name} a_max {oc.a_max_m_s2:g}: T {res.duration_s:.3f} s; L2 optimised {tw['optimised']['L2_um']:.1f}, "
            f"baseline {tw['baseline']['L2_um']:.1f}, stage 1 {tw['stage1']['L2_um']:.1f} um; "
            f"{res.wall_s:.1f} s; {res.stage1.status}; {res.stage2.status}"
        )
    metrics = {
        "a_max_m_s2": oc.a_max_m_s2,
        "model": oc.results.ann,
        "cases": cases,
        "optimise_wall_s": wall_all,
        "all_improve": all_improve(cases),
    }
    traces["model"] = np.array(oc.results.ann)
    write_npz(ctx.out(cfg.paths.results_dir) / f"{tag(oc.a_max_m_s2)}.npz", **traces)
    metrics_file = ctx.out(cfg.paths.metrics_dir) / f"ch2_results_{tag(oc.a_max_m_s2)}.json"
    write_json(metrics_file, metrics)
    with stage_run(cfg, ctx, {"a_max": f"{oc.a_max_m_s2:g}"}) as log:
        for name, c in cases.items():
            log.metrics(
                {
                    f"{name}_T_s": c["duration_s"],
                    f"{name}_L2_optimised_um": c["twin_um"]["optimised"]["L2_um"],
                    f"{name}_L2_baseline_um": c["twin_um"]["baseline"]["L2_um"],
                }
            )
        log.artifact(metrics_file)
    return metrics
