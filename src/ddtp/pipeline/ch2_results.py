"""Stage ``ch2_results``: the experimental results of Sec. 2.5 at one a_max (Table 2.2's rows).

For every test shape (letters u, r, c, h and the airfoil): stage 1 -> stage 2 (2.8)-(2.10), then
on the stage twin, each with the same held tail after the end:

- ``optimised``: the two-stage input;
- ``stage1``: stage 1's input alone (resampled to the input rate, projected onto the machine's
  input limits);
- ``baseline``: the non-optimised input of the same duration T, r(t) = Xi(t S / T), projected
  onto the machine's input limits (at a sharp corner such as the airfoil's trailing edge the
  raw one asks for more than the machine's 40 m/s^2 on short trajectories, and the stage
  refuses it);
- ``kinematic``: the model-free time-optimal traversal under the same a_max and v_max (the
  baseline the thesis's future work asks for), with its own duration.

and the ANN's prediction sigma on the optimised input (its output on the twin against the
model's prediction), per axis (Fig. 2.6).

Deviation norms L1, L2, L_inf (2.11) use the exact point-to-segment distance to the contour.
Writes ``<results_dir>/a_max_<a>.npz`` (the traces, for the figures) and
``<metrics_dir>/ch2_results_a_max_<a>.json`` (norms, times, solver statuses).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from ddtp.cli import StageContext
from ddtp.config.schema import Config
from ddtp.errors import DataError
from ddtp.geometry.contour import deviation_norms
from ddtp.geometry.kinematics import time_optimal_profile
from ddtp.geometry.references import constant_speed, from_profile
from ddtp.geometry.store import load_contours
from ddtp.io import atomic_path, write_json
from ddtp.model.ann import load_pair
from ddtp.names import a_max_tag as tag
from ddtp.optim.two_stage import hold, optimise_many, project_input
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
    folder = ctx.inp(oc.results.ann)
    models = load_pair(folder, history=cfg.model.history, rate_hz=float(cfg.plant.input_rate_hz))
    twin = StageTwin(cfg.plant)
    rng = np.random.default_rng(oc.results.seed)
    rate = float(cfg.plant.input_rate_hz)
    cases: dict[str, Any] = {}
    traces: dict[str, np.ndarray] = {}
    # the optimisations in parallel; then, shape by shape in order, the twin (one noise stream)
    t0 = time.perf_counter()
    results = optimise_many([(contours[name], oc) for name in oc.results.shapes], lti, models, cfg.plant, cfg.workers)
    wall_all = time.perf_counter() - t0
    for name, res in zip(oc.results.shapes, results):
        contour = contours[name]
        wall = res.wall_s
        prof = time_optimal_profile(contour, oc.a_max_m_s2, oc.v_max_m_s, ds=2e-5)
        inputs = {
            "optimised": res.r_m,
            "stage1": hold(res.r_stage1_m, res.settle),
            "baseline": hold(
                project_input(constant_speed(contour, res.duration_s, rate), rate, oc, cfg.plant), res.settle
            ),
            "kinematic": hold(from_profile(contour, prof, rate), res.settle),
        }
        outs = twin.run(list(inputs.values()), rng, names=[f"{name} {k}" for k in inputs])
        case: dict[str, Any] = {
            "duration_s": res.duration_s,
            "kinematic_duration_s": prof.duration,
            "solve_s": wall,
            **res.summary(),
            "twin_um": {},
            "predicted_um": {},
        }
        for (kind, r), g in zip(inputs.items(), outs):
            case["twin_um"][kind] = deviation_norms(contour, g).as_um()
            traces[f"{name}/{kind}/r"] = r
            traces[f"{name}/{kind}/gamma"] = g
        assert res.stage2 is not None
        case["predicted_um"]["optimised"] = deviation_norms(contour, res.stage2.gamma_m).as_um()
        # the ANN's prediction error on the optimised input it produced (Fig. 2.6: sigma vs a_max)
        r_opt, g_opt = inputs["optimised"], outs[0]
        case["ann_sigma_um"] = {
            ax: float(np.std(g_opt[:, k] - models[k].predict([r_opt[:, k]])[0]) * 1e6) for k, ax in enumerate("xy")
        }
        base, opt = case["twin_um"]["baseline"], case["twin_um"]["optimised"]
        case["improvement_pct"] = {k: 100.0 * (1.0 - opt[k] / base[k]) for k in base}
        traces[f"{name}/xi_bar"] = res.xi_bar_m
        traces[f"{name}/optimised/predicted"] = res.stage2.gamma_m  # the ANN's prediction, same samples
        traces[f"{name}/duration_s"] = np.array(res.duration_s)
        traces[f"{name}/kinematic_duration_s"] = np.array(prof.duration)
        cases[name] = case
        print(
            f"{name} a_max {oc.a_max_m_s2:g}: T {res.duration_s:.3f} s; L2 optimised {opt['L2_um']:.1f}, "
            f"baseline {base['L2_um']:.1f}, stage 1 {case['twin_um']['stage1']['L2_um']:.1f} um; "
            f"{wall:.1f} s; {res.stage1.status}; {res.stage2.status}"
        )
    metrics = {
        "a_max_m_s2": oc.a_max_m_s2,
        "model": oc.results.ann,
        "cases": cases,
        "optimise_wall_s": wall_all,
        "all_improve": all(v > 0 for c in cases.values() for v in c["improvement_pct"].values()),
    }
    traces["model"] = np.array(oc.results.ann)
    out_npz = ctx.out(cfg.paths.results_dir) / f"{tag(oc.a_max_m_s2)}.npz"
    out_npz.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(out_npz) as tmp:
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, **traces)
    write_json(ctx.out(cfg.paths.metrics_dir) / f"ch2_results_{tag(oc.a_max_m_s2)}.json", metrics)
    with stage_run(cfg, ctx, {"a_max": f"{oc.a_max_m_s2:g}"}) as log:
        for name, c in cases.items():
            log.metrics(
                {
                    f"{name}_T_s": c["duration_s"],
                    f"{name}_L2_optimised_um": c["twin_um"]["optimised"]["L2_um"],
                    f"{name}_L2_baseline_um": c["twin_um"]["baseline"]["L2_um"],
                }
            )
        log.artifact(ctx.out(cfg.paths.metrics_dir) / f"ch2_results_{tag(oc.a_max_m_s2)}.json")
    return metrics
