"""Stage ``ablation``: each departure of our two-stage problem from the thesis's (2.8) and (2.10),
switched back alone (``optim.ablation.variants``), on the test shapes at Table 2.2's a_max.

Every variant solves stage 1 -> stage 2 with the same models as ``ch2_results`` and runs its input on
the twin (one seeded noise stream per variant, the cases in the same order), so the rows differ only
in the settings a variant changes.  Writes ``<tables_dir>/ablation.md`` (per variant and a_max: T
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
from ddtp.status import SolverStatus
from ddtp.sysid import LTIModel
from ddtp.tracking import stage_run

OURS = "ours"


def variant_settings(cfg: Config) -> dict[str, Any]:
    """name -> the optim settings of each variant: ours, then each of ``optim.ablation.variants``
    merged over them (a key that is not a setting is a :class:`ConfigError` naming it)."""
    out = {OURS: cfg.optim}
    for name, change in cfg.optim.ablation.variants.items():
        if name == OURS:
            raise ConfigError(f"optim.ablation.variants.{name}", f"'{OURS}' names our own settings")
        try:
            out[name] = OmegaConf.merge(cfg.optim, change)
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
    results = optimise_many(jobs, lti, models, cfg.plant, cfg.workers)
    twin = StageTwin(cfg.plant)
    rows = []
    for v in variants:
        mine = [(k, r) for k, r in zip(keys, results) if k[0] == v]
        outs = twin.run([r.r_m for _, r in mine], np.random.default_rng(cfg.optim.results.seed))
        for ((_, a, s), res), g in zip(mine, outs):
            rows.append(
                {
                    "variant": v,
                    "a_max_m_s2": a,
                    "shape": s,
                    "T_s": res.duration_s,
                    "twin_L2_um": deviation_norms(contours[s], g).as_um()["L2_um"],
                    "solve_s": res.wall_s,
                    "stage1_status": str(res.stage1.status),
                    "stage2_status": str(res.stage2.status) if res.stage2 else "",
                    "converged": res.stage1.status == SolverStatus.CONVERGED,
                }
            )
    ours = {(r["a_max_m_s2"], r["shape"]): r for r in rows if r["variant"] == OURS}
    for r in rows:
        r["T_over_ours"] = r["T_s"] / ours[(r["a_max_m_s2"], r["shape"])]["T_s"]
    summary = []
    for v in variants:
        for a in map(float, ab.a_max):
            sel = [r for r in rows if r["variant"] == v and r["a_max_m_s2"] == a]
            summary.append(
                {
                    "variant": v,
                    "a_max": a,
                    "T / ours": float(np.mean([r["T_over_ours"] for r in sel])),
                    "twin L2 µm": float(np.mean([r["twin_L2_um"] for r in sel])),
                    "solve s": float(np.mean([r["solve_s"] for r in sel])),
                    "stage 1 converged": f"{sum(r['converged'] for r in sel)}/{len(sel)}",
                }
            )
    verdict = _verdict(summary)
    tables = ctx.out(cfg.paths.tables_dir)
    text = "\n".join(
        [
            "# Ablation: our departures from (2.8) and (2.10), each switched back alone",
            "",
            f"Written by the `ablation` stage. Shapes {', '.join(ab.shapes)}; the means over them per variant and a_max "
            "(`T / ours`: each shape's T over ours, averaged). Ours: `conf/optim/default.yaml`; each variant changes "
            "only the settings below. Every case: `ablation.csv`.",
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
        log.metrics({f"{r['variant']}/a_max_{r['a_max']:g}/L2_um": r["twin L2 µm"] for r in summary})
        log.artifact(tables / "ablation.md")
    for ln in verdict:
        print(ln)
    return metrics


def _settings_text(change: Any, prefix: str = "optim.") -> str:
    """A variant's settings as ``key = value`` pairs (``optim.stage1.smoothness_weight = 1.0``)."""
    change = OmegaConf.to_container(change) if OmegaConf.is_config(change) else change
    if not isinstance(change, dict):
        return f"`{prefix[:-1]} = {change}`"
    return ", ".join(_settings_text(v, f"{prefix}{k}.") for k, v in change.items())


def _verdict(summary: list[dict[str, Any]]) -> list[str]:
    """One line per variant: whether, at every a_max, switching it back gave a lower mean twin L2 at a
    mean T no longer than ours (then our default should follow the thesis)."""
    ours = {r["a_max"]: r for r in summary if r["variant"] == OURS}
    lines = [""]
    for v in dict.fromkeys(r["variant"] for r in summary if r["variant"] != OURS):
        sel = [r for r in summary if r["variant"] == v]
        better = all(r["twin L2 µm"] < ours[r["a_max"]]["twin L2 µm"] and r["T / ours"] <= 1.0 for r in sel)
        l2 = ", ".join(f"{ours[r['a_max']]['twin L2 µm']:.1f} → {r['twin L2 µm']:.1f} µm" for r in sel)
        t = ", ".join(f"{100 * (r['T / ours'] - 1):+.1f} %" for r in sel)
        a_max = ", ".join(f"{r['a_max']:g}" for r in sel)
        lines.append(
            f"- `{v}`: mean twin L2 {l2}, T {t} (a_max {a_max}): "
            + ("**the thesis's form is better here: the default should follow it**." if better else "ours stays.")
        )
    return lines
