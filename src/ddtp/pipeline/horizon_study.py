"""Stage ``horizon_study``: Fig. 2.12, stage 1 with a receding horizon against the one-shot solve.

For every test shape at ``optim.a_max_m_s2``, with the study's N and band
(``optim.horizon_study``): the trajectory time T and the IPOPT time of stage 1 solved with
windows of H points (:func:`ddtp.optim.receding.solve_stage1_receding`), both normalised by the
one-shot solve (H = N), for the letters (times summed over u, r, c, h) and the airfoil
(:func:`ddtp.optim.receding.horizon_groups`).
Writes ``reports/figures/fig_2_12_horizon.png`` and ``<metrics_dir>/horizon_study.json``.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from ddtp.cli import StageContext
from ddtp.config.schema import Config
from ddtp.geometry.store import load_contours
from ddtp.io import write_json
from ddtp.names import CH2_GROUPS as GROUPS
from ddtp.optim.receding import horizon_groups, horizon_row, solve_stage1_receding
from ddtp.optim.two_stage import check_limits, stage1_problem
from ddtp.parallel import call, process_map
from ddtp.plotting.chapter2 import fig_horizon
from ddtp.sysid import LTIModel
from ddtp.tracking import stage_run


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    oc, hs = cfg.optim, cfg.optim.horizon_study
    check_limits(oc, cfg.plant)
    contours = load_contours(ctx.inp(cfg.paths.geometry))
    lti = LTIModel.load(ctx.inp(cfg.paths.linear_model))
    ocs = dataclasses.replace(oc, tolerance_m=hs.tolerance_m)
    horizons = sorted({min(h, hs.n_points) for h in hs.horizons} | {hs.n_points})
    jobs = [
        (name, h, dataclasses.replace(stage1_problem(contours[name], lti, ocs, cfg.plant), n_points=hs.n_points))
        for name in oc.results.shapes
        for h in horizons
    ]
    # the solves side by side, one worker per core with one thread each (ddtp.parallel).  The
    # receding-horizon T at H < N follows IPOPT's rounding, which depends on MUMPS's BLAS threads
    # (letter r, H 16: 0.79 s with two threads, 0.62 s with one, each run repeatable)
    results = process_map(call, [(solve_stage1_receding, (p, h)) for _, h, p in jobs], cfg.workers)
    per_shape: dict[str, list[dict[str, Any]]] = {}
    for (name, h, _), res in zip(jobs, results):
        per_shape.setdefault(name, []).append(horizon_row(h, res))
        print(
            f"horizon_study: {name} H {h}: T {res.duration_s:.3f} s, {res.problems} problems, {res.solve_s:.2f} s, "
            f"{'ok' if res.success else 'FAILED: ' + ', '.join(sorted(set(res.statuses)))}",
            flush=True,
        )
    groups = horizon_groups(per_shape, GROUPS)
    fig_path = ctx.out(cfg.paths.figures_dir) / "fig_2_12_horizon.png"
    fig_horizon(groups, hs.n_points, hs.tolerance_m, oc.a_max_m_s2, fig_path)
    out = {
        "a_max_m_s2": oc.a_max_m_s2,
        "n_points": hs.n_points,
        "tolerance_m": hs.tolerance_m,
        "per_shape": per_shape,
        "groups": groups,
    }
    write_json(ctx.out(cfg.paths.metrics_dir) / "horizon_study.json", out)
    with stage_run(cfg, ctx) as log:
        for g, rows in groups.items():
            for r in rows:
                log.metrics({f"{g}_T_rel_H{r['H']}": r["T_rel"], f"{g}_solve_rel_H{r['H']}": r["solve_rel"]})
        log.artifact(fig_path, "figures")
    return out
