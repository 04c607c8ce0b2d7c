"""Stage ``ilc_models``: Table 3.1 (the three models and their sigma) and Fig. 3.10 (NL1's staircase).

Table 3.1: sigma of each model's prediction error e = gamma - gamma_hat on twin data whose
inputs were designed with accelerations up to ``ilc.table_3_1.max_acceleration_m_s2`` (the
validation split of the logs ``ilc.table_3_1.logs``: held out from every model's fit), both
axes pooled, beside the thesis's 236.4 / 16.50 / 11.27 um.  LM predicts through the lifted
matrix G of :class:`ddtp.ilc.LiftedLinearGradient` (y = u(0) + G (u - u(0))), so the table also
checks the lifted form the ILC uses against the twin.

Fig. 3.10: NL1's x output for the linear input u = {l, 2l, ..., 80l} (its 80-sample window),
l in [l0, l0 (1 + 5e-6)], minus the least-squares line through those outputs.  The thesis (l0 =
1 m) reads its staircase as the piecewise-linear LeakyReLU network's kinks.  We draw three
families: the thesis's, run as the pipeline runs the network (offset-free window in float64,
features in float32: at l0 = 1 m they are ~1e4 training standard deviations, where float32
rounding of the features is what varies); the same with the absolute positions rounded to
float32 first (the spacing at 80 m is 7.6 um, a staircase of that step: what a
single-precision network fed absolute positions sees); and the same shape at l0 = 0.05 m/s x dt,
inside the training data.  Which explanation holds for the thesis's network we cannot tell.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from ddtp.cli import StageContext
from ddtp.config.schema import Config
from ddtp.errors import DataError
from ddtp.experiments.dataset import TrajectorySet
from ddtp.ilc import LiftedLinearGradient
from ddtp.io import atomic_path, write_json, write_text
from ddtp.model.ann import load_pair
from ddtp.model.sensitivity import count_steps, staircase
from ddtp.pipeline.ilc_common import gradient_model
from ddtp.plotting.chapter3 import fig_staircase
from ddtp.reports import fmt, load_thesis_results, table_metrics
from ddtp.tracking import stage_run

TABLE = "table_3_1"


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    ic = cfg.ilc
    rate = float(cfg.plant.input_rate_hz)
    thesis = {r["model"]: r for r in load_thesis_results(ctx.inp(cfg.paths.thesis_results))["table_3_1"]["rows"]}
    trajs = []
    for name in ic.table_3_1.logs:
        logs = TrajectorySet.read(ctx.inp(cfg.paths.logs_dir) / f"{name}.parquet", require_outputs=True)
        trajs += [
            t
            for t in logs.select(split="validation")
            if t.designed_acceleration(rate) <= ic.table_3_1.max_acceleration_m_s2 + 1e-9
        ]
    if not trajs:
        raise DataError(
            ctx.inp(cfg.paths.logs_dir),
            f"no validation trajectory of {ic.table_3_1.logs} was designed with "
            f"accelerations up to {ic.table_3_1.max_acceleration_m_s2} m/s^2 (ilc.table_3_1)",
        )
    lm_ilc = gradient_model(cfg, ctx.root, "lm")  # the truncated one the campaigns use
    lm = LiftedLinearGradient(lm_ilc.lti, rate)  # every Markov parameter
    rtol = lm_ilc.rtol
    nl1 = gradient_model(cfg, ctx.root, "nl1").models
    nl2 = load_pair(ctx.inp(ic.processes["nl2"].model or ""), rate_hz=rate)
    errors: dict[str, list[np.ndarray]] = {"LM": [], "NL1": [], "NL2": []}
    truncated: list[np.ndarray] = []
    for t in trajs:
        errors["LM"].append(t.gamma - lm.predict_lifted(t.r))
        truncated.append(t.gamma - lm_ilc.predict_lifted(t.r))
        for label, pair in (("NL1", nl1), ("NL2", nl2)):
            pred = np.column_stack([pair[k].predict([t.r[:, k]])[0] for k in range(2)])
            errors[label].append(t.gamma - pred)
    rows = []
    for label, errs in errors.items():
        e = np.concatenate(errs)
        rows.append(
            {
                "model": label,
                "history_ms": {
                    "LM": None,
                    "NL1": nl1[0].spec.history / rate * 1e3,
                    "NL2": nl2[0].spec.history / rate * 1e3,
                }[label],
                "sigma_um": float(e.std() * 1e6),
                "sigma_x_um": float(e[:, 0].std() * 1e6),
                "sigma_y_um": float(e[:, 1].std() * 1e6),
                "mu_um": float(e.mean() * 1e6),
                "thesis_sigma_um": float(thesis[label]["sigma_um"]),
                "description": thesis[label]["description"],
            }
        )
    samples = int(sum(len(t.r) for t in trajs))
    sigma_truncated = float(np.concatenate(truncated).std() * 1e6)
    sc = ic.staircase
    families = {  # label -> (l0, round absolute inputs to float32)
        f"l0 = {sc.l0_m:g} m (thesis)": (sc.l0_m, False),
        f"l0 = {sc.l0_m:g} m, absolute inputs rounded to float32": (sc.l0_m, True),
        f"l0 = {sc.l0_in_range_m:g} m (inside the training data)": (sc.l0_in_range_m, False),
    }
    curves, steps, spans = {}, {}, {}
    for label, (l0, f32) in families.items():
        _, dev = staircase(nl1[0], l0, sc.relative_range, sc.points, float32_inputs=f32)
        curves[label] = dev
        steps[label] = count_steps(dev, 1e-7)
        spans[label] = float(np.ptp(dev) * 1e6)
    rel = sc.relative_range * np.linspace(0.0, 1.0, sc.points)
    fig = ctx.out(cfg.paths.figures_dir) / "fig_3_10_nl1_staircase.png"
    fig_staircase(rel, curves, fig)
    tables = ctx.out(cfg.paths.tables_dir)
    with atomic_path(tables / f"{TABLE}.csv") as tmp:
        pd.DataFrame(rows).to_csv(tmp, index=False, float_format="%.3f")
    lines = [
        "# Table 3.1: the three models of Chapter 3 and their prediction error σ [µm]",
        "",
        f"Measured by the `ilc_models` stage, profile `{cfg.profile_name}`: e = γ − γ̂ (twin output minus model",
        f"prediction), both axes pooled, on {len(trajs)} held-out twin trajectories ({samples} samples; validation",
        f"split of {', '.join(ic.table_3_1.logs)}) designed with accelerations up to {ic.table_3_1.max_acceleration_m_s2:g} m/s².",
        "LM predicts through its lifted matrix (Markov parameters down to 1e-6 of the largest). The ILC's gradient drops",
        f"those below {rtol:g} of the largest (ilc.gradients.lm.rtol): as a predictor that truncated matrix has σ = "
        f"{sigma_truncated:.1f} µm here (the dropped tail adds up over these seconds-long trajectories), as a gradient it",
        "gives the same ILC iterates (see `reports/benchmarks.md` for its speed).",
        "",
        "| model | description | history | σ | σ x | σ y | μ | thesis σ |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        hist = "—" if r["history_ms"] is None else f"{r['history_ms']:g} ms"
        lines.append(
            f"| {r['model']} | {r['description']} | {hist} | {fmt(r['sigma_um'], 2)} | {fmt(r['sigma_x_um'], 2)} | "
            f"{fmt(r['sigma_y_um'], 2)} | {fmt(r['mu_um'], 2)} | {fmt(r['thesis_sigma_um'], 2)} |"
        )
    lines += [
        "",
        f"Fig. 3.10: NL1's x output along u = {{l, …, 80 l}}, l ∈ [l0, l0·(1 + {sc.relative_range:g})], minus its"
        f" least-squares line, {sc.points} points (float32 spacing at 80 m: {np.spacing(np.float32(80.0)) * 1e6:.1f} µm):",
        "",
        "| family | residual span [µm] | jumps > 0.1 µm |",
        "|---|---|---|",
    ]
    lines += [f"| {k} | {spans[k]:.3g} | {steps[k]} |" for k in curves]
    lines.append("")
    write_text(tables / f"{TABLE}.md", "\n".join(lines))
    metrics = {
        "rows": rows,
        "lm_truncated_sigma_um": sigma_truncated,
        "trajectories": len(trajs),
        "samples": samples,
        "staircase_steps": steps,
        "staircase_span_um": spans,
    }
    mpath = ctx.out(cfg.paths.metrics_dir) / "ilc_models.json"
    write_json(mpath, metrics)
    with stage_run(cfg, ctx) as log:
        log.metrics({f"sigma_{r['model']}_um": r["sigma_um"] for r in rows})
        log.metrics(table_metrics("table_3_1", rows, ["model"]))  # every cell
        log.artifact(tables / f"{TABLE}.md", "tables")
        log.artifact(fig, "figures")
        log.artifact(mpath)
    print(
        "table 3.1: "
        + ", ".join(f"{r['model']} {r['sigma_um']:.2f} um (thesis {r['thesis_sigma_um']:g})" for r in rows)
        + f"; staircase steps {steps}, spans {spans} um"
    )
    return metrics
