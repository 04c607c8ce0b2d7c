"""Stage ``horizon_study``: Fig. 2.12, stage 1 with a receding horizon against the one-shot solve.

For every test shape at ``optim.a_max_m_s2``, with the study's N and band (``optim.horizon_study``):
the trajectory time T and the IPOPT time of stage 1 solved with windows of H points
(:func:`ddtp.optim.receding.horizon_study`), normalised by the one-shot solve (H = N), for the
letters (summed over u, r, c, h) and the airfoil (:func:`ddtp.optim.receding.horizon_groups`).
Writes ``reports/figures/fig_2_12_horizon.png`` and ``<metrics_dir>/horizon_study.json``.
"""

from __future__ import annotations

from typing import Any

from ddtp.cli import StageContext
from ddtp.config.schema import Config
from ddtp.geometry.store import load_contours
from ddtp.names import CH2_GROUPS
from ddtp.optim.receding import horizon_groups, horizon_metrics, horizon_study
from ddtp.optim.two_stage import check_limits
from ddtp.plotting.chapter2 import fig_horizon
from ddtp.sysid import LTIModel
from ddtp.tracking import publish


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    oc, hs = cfg.optim, cfg.optim.horizon_study
    check_limits(oc, cfg.plant)
    contours = load_contours(ctx.inp(cfg.paths.geometry))
    lti = LTIModel.load(ctx.inp(cfg.paths.linear_model))
    shapes = {name: contours[name] for name in oc.results.shapes}
    per_shape = horizon_study(shapes, lti, oc, cfg.plant, hs.horizons, hs.n_points, hs.tolerance_m, cfg.workers)
    groups = horizon_groups(per_shape, CH2_GROUPS)
    fig_path = ctx.out(cfg.paths.figures_dir) / "fig_2_12_horizon.png"
    fig_horizon(groups, hs.n_points, hs.tolerance_m, oc.a_max_m_s2, fig_path)
    out = {
        "a_max_m_s2": oc.a_max_m_s2,
        "n_points": hs.n_points,
        "tolerance_m": hs.tolerance_m,
        "per_shape": per_shape,
        "groups": groups,
    }
    publish(cfg, ctx, out, artifacts={"figures": fig_path}, logged=horizon_metrics(groups))
    print(f"horizon_study: {len(per_shape)} shapes, H up to {hs.n_points} -> {fig_path}")
    return out
