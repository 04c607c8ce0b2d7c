"""Stage ``ablation``: each departure of our two-stage problem from the thesis's (2.8) and (2.10),
switched back alone (``optim.ablation.variants``), on the test shapes at Table 2.2's a_max.

Every variant solves stage 1 -> stage 2 with the same models as ``ch2_results`` and runs its input on
the twin (one seeded noise stream per variant, the cases in the same order), so the rows differ only
in the settings a variant changes.  A case whose stage 1 did not converge (IPOPT's iteration budget,
or infeasible) has no answer: it gets no stage 2 and no twin run, and the means compare a variant with
ours on the shapes both solved (refining such a case's last iterate, often many times too long, cost
most of this stage's time and scored a trajectory no user would be handed).  Writes ``<tables_dir>/ablation.md`` (per variant and a_max: T
relative to ours, twin L2, solve time, how many solves converged), ``ablation.csv`` (every case) and
``<metrics_dir>/ablation.json``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from omegaconf import OmegaConf

from ddtp.cli import StageContext
from ddtp.config.schema import Config
from ddtp.errors import ConfigError, DataError
from ddtp.geometry.contour import deviation_norms
from ddtp.geometry.store import load_contours
from ddtp.io import write_csv, write_json, write_text
from ddtp.model.ann import load_pair
from ddtp.optim.two_stage import optimise_many
from ddtp.plant import StageTwin
from ddtp.reports import markdown_table
from ddtp.sysid import LTIModel
from ddtp.tracking import stage_run

OURS = "ours"


def variant_settings(cfg: Config) -> dict[str, Any]:
    """name -> the optim settings of each variant: ours, then each of ``optim.ablation.variants``
    merged over them with stage 1's IPOPT budget ``optim.ablation.max_iterations`` (a variant may set
    its own; a key that is not a setting is a :class:`ConfigError` naming it)."""
    out = {OURS: cfg.optim}
    budget = {"stage1": {"max_iterations": cfg.optim.ablation.max_iterations}}
    for name, change in cfg.optim.ablation.variants.items():
        if name == OURS:
            raise ConfigError(f"optim.ablation.variants.{name}", f"'{OURS}' names our own settings")
        try:
            out[name] = OmegaConf.merge(cfg.optim, budget, change)
        except Exception as exc:  # omegaconf's validation errors: a key or a type the settings lack
            raise ConfigError(f"optim.ablation.variants.{name}", str(exc).splitlines()[0]) from exc
    return out


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    ab = cfg.optim.ablation
    contours = load_contours(ctx.inp(cfg.paths.geometry))
    missing = [s for s in ab.shapes if s not in contours]
    if missing:
        raise DataError(ctx.inp(cfg.paths.geometry), f"holds no contour named {missing} (optim.ablation.shapes)")
    variants = variant_settings(cfg)
    lti = LTIModel.load(ctx.inp(cfg.paths.linear_model))
    models = load_pair(
        ctx.inp(cfg.optim.results.ann), history=cfg.model.history, rate_hz=float(cfg.plant.input_rate_hz)
    )
    keys = [(v, float(a), s) for v in variants for a in ab.a_max for s in ab.shapes]
    jobs = []
    for v, a, s in keys:
        oc = OmegaConf.merge(variants[v], {"a_max_m_s2": a})
        jobs.append((contours[s], oc))
    # a variant whose stage 1 did not converge has no answer to refine or run: no stage 2, no twin
    results = optimise_many(jobs, lti, models, cfg.plant, cfg.workers, refine_failed=False)
    twin = StageTwin(cfg.plant)
    rows = []
    for v in variants:
        mine = [(k, r) for k, r in zip(keys, results) if k[0] == v]
        solved = [(k, r) for k, r in mine if r.stage1.success]
        outs = dict(
            zip(
                (k for k, _ in solved),
                twin.run([r.r_m for _, r in solved], np.random.default_rng(cfg.optim.results.seed)),
            )
        )
        for key, res in mine:
            _, a, s = key
            rows.append(
                {
                    "variant": v,
                    "a_max_m_s2": a,
                    "shape": s,
                    "T_s": res.duration_s,
                    "twin_L2_um": deviation_norms(contours[s], outs[key]).as_um()["L2_um"] if key in outs else np.nan,
                    "solve_s": res.wall_s,
                    "stage1_status": str(res.stage1.status),
                    "stage2_status": str(res.stage2.status) if res.stage2 else "",
                    "converged": res.stage1.success,
                }
            )
    ours = {(r["a_max_m_s2"], r["shape"]): r for r in rows if r["variant"] == OURS}
    for r in rows:  # compared where both have an answer
        mine = ours[(r["a_max_m_s2"], r["shape"])]
        r["scored"] = r["converged"] and mine["converged"]
        r["T_over_ours"] = r["T_s"] / mine["T_s"] if r["scored"] else np.nan
    summary = []
    for v in variants:
        for a in map(float, ab.a_max):
            sel = [r for r in rows if r["variant"] == v and r["a_max_m_s2"] == a]
            done = [r for r in sel if r["scored"]]
            summary.append(
                {
                    "variant": v,
                    "a_max": a,
                    "stage 1 converged": f"{sum(r['converged'] for r in sel)}/{len(sel)}",
                    "T / ours": _mean([r["T_over_ours"] for r in done]),
                    "twin L2 µm": _mean([r["twin_L2_um"] for r in done]),
                    "ours on those shapes µm": _mean([ours[(a, r["shape"])]["twin_L2_um"] for r in done]),
                    "solve s": float(np.mean([r["solve_s"] for r in sel])),
                }
            )
    verdict = _verdict(summary)
    tables = ctx.out(cfg.paths.tables_dir)
    text = "\n".join(
        [
            "# Ablation: our departures from (2.8) and (2.10), each switched back alone",
            "",
            f"Written by the `ablation` stage. Shapes {', '.join(ab.shapes)}; per variant and a_max, the means over the "
            "shapes whose stage 1 converged, in the variant and in ours (`T / ours`: each shape's T over ours, averaged; beside the twin L2, ours "
            "on the same shapes). A stage 1 that did not converge has no answer: it gets no stage 2 and no twin run. "
            "Ours: `conf/optim/default.yaml`; each variant changes only the settings below. Every case: `ablation.csv`.",
            "",
            *[f"- `{v}`: {_settings_text(c)}" for v, c in cfg.optim.ablation.variants.items()],
            "",
            markdown_table(summary, list(summary[0].keys()), digits=3),
            *verdict,
        ]
    )
    for r in rows:
        print(
            f"{r['variant']} {r['shape']} a_max {r['a_max_m_s2']:g}: T {r['T_s']:.3f} s, twin L2 {r['twin_L2_um']:.1f} um, "
            f"{r['solve_s']:.1f} s; {r['stage1_status']}; {r['stage2_status']}"
        )
    write_text(tables / "ablation.md", text + "\n")
    write_csv(tables / "ablation.csv", rows)
    metrics = {"summary": summary, "verdict": verdict}
    write_json(ctx.out(cfg.paths.metrics_dir) / "ablation.json", metrics)
    with stage_run(cfg, ctx) as log:
        log.metrics(
            {
                f"{r['variant']}/a_max_{r['a_max']:g}/L2_um": r["twin L2 µm"]
                for r in summary
                if not np.isnan(r["twin L2 µm"])
            }
        )
        log.artifact(tables / "ablation.md")
    for ln in verdict:
        print(ln)
    return metrics


def _mean(values: list[float]) -> float:
    """The mean, NaN for none (written as a dash in the table)."""
    return float(np.mean(values)) if values else float("nan")


def _settings_text(change: Any, prefix: str = "optim.") -> str:
    """A variant's settings as ``key = value`` pairs (``optim.stage1.smoothness_weight = 1.0``)."""
    change = OmegaConf.to_container(change) if OmegaConf.is_config(change) else change
    if not isinstance(change, dict):
        return f"`{prefix[:-1]} = {change}`"
    return ", ".join(_settings_text(v, f"{prefix}{k}.") for k, v in change.items())


def _verdict(summary: list[dict[str, Any]]) -> list[str]:
    """One line per variant: whether, at every a_max, switching it back gave a lower mean twin L2 than
    ours on the same shapes at a mean T no longer than ours, with every stage 1 converged (then our
    default should follow the thesis)."""
    lines = [""]
    for v in dict.fromkeys(r["variant"] for r in summary if r["variant"] != OURS):
        sel = [r for r in summary if r["variant"] == v]
        solved = [r for r in sel if not np.isnan(r["twin L2 µm"])]
        all_converged = all(r["stage 1 converged"].split("/")[0] == r["stage 1 converged"].split("/")[1] for r in sel)
        better = all_converged and all(
            r["twin L2 µm"] < r["ours on those shapes µm"] and r["T / ours"] <= 1.0 for r in sel
        )
        l2 = ", ".join(f"{r['ours on those shapes µm']:.1f} → {r['twin L2 µm']:.1f} µm" for r in solved)
        t = ", ".join(f"{100 * (r['T / ours'] - 1):+.1f} %" for r in solved)
        a_max = ", ".join(f"{r['a_max']:g}" for r in solved)
        conv = ", ".join(f"{r['stage 1 converged']} at a_max {r['a_max']:g}" for r in sel)
        head = f"- `{v}`: " + (f"mean twin L2 {l2}, T {t} (a_max {a_max}); " if solved else "")
        lines.append(
            head
            + f"stage 1 converged {conv}: "
            + ("**the thesis's form is better here: the default should follow it**." if better else "ours stays.")
        )
    return lines
