"""Stage ``ch2_results``: the experimental results of Sec. 2.5 at one a_max (Table 2.2's rows).

For every test shape (``optim.results.shapes``): stage 1 -> stage 2 (2.8)-(2.10), then on the stage
twin the optimised input, stage 1's alone, the non-optimised baseline of the same duration and the
kinematic time-optimal traversal, and the ANN's prediction σ per axis (Fig. 2.6)
(:func:`ddtp.optim.evaluation.evaluate_on_twin`).  Writes ``<results_dir>/a_max_<a>.npz`` (the
traces, for the figures) and ``<metrics_dir>/ch2_results_a_max_<a>.json`` (norms, times, statuses).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from ddtp.cli import StageContext
from ddtp.config.schema import Config
from ddtp.errors import DataError
from ddtp.geometry.store import load_contours
from ddtp.io import write_npz
from ddtp.model.ann import load_pair
from ddtp.names import a_max_tag as tag
from ddtp.optim.evaluation import all_improve, case_metrics, evaluate_on_twin
from ddtp.optim.two_stage import optimise_many
from ddtp.plant import StageTwin
from ddtp.sysid import LTIModel
from ddtp.tracking import publish


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    oc, shapes = cfg.optim, cfg.optim.results.shapes
    contours = load_contours(ctx.inp(cfg.paths.geometry))
    missing = [s for s in shapes if s not in contours]
    if missing:
        raise DataError(ctx.inp(cfg.paths.geometry), f"holds no contour named {missing} (optim.results.shapes)")
    lti = LTIModel.load(ctx.inp(cfg.paths.linear_model))
    models = load_pair(ctx.inp(oc.results.ann), history=cfg.model.history, rate_hz=float(cfg.plant.input_rate_hz))
    t0 = time.perf_counter()  # the optimisations in parallel; then, shape by shape, the twin
    results = optimise_many([(contours[name], oc) for name in shapes], lti, models, cfg.plant, cfg.workers)
    wall_all = time.perf_counter() - t0
    twin, rng = StageTwin(cfg.plant), np.random.default_rng(oc.results.seed)
    cases, traces = evaluate_on_twin(shapes, results, oc, cfg.plant, twin, rng, models)
    metrics = {
        "a_max_m_s2": oc.a_max_m_s2,
        "model": oc.results.ann,
        "cases": cases,
        "optimise_wall_s": wall_all,
        "all_improve": all_improve(cases),
    }
    write_npz(ctx.out(cfg.paths.results_dir) / f"{tag(oc.a_max_m_s2)}.npz", **traces, model=np.array(oc.results.ann))
    name = f"ch2_results_{tag(oc.a_max_m_s2)}"
    publish(cfg, ctx, metrics, name=name, logged=case_metrics(cases), tags={"a_max": f"{oc.a_max_m_s2:g}"})
    print(f"{name}: {len(cases)} shapes optimised and run on the twin, all improve: {metrics['all_improve']}")
    return metrics
