"""Stage ``ch2_figures``: the figures of Sec. 2.5 drawn from the ``ch2_results`` traces.

- Fig. 2.8: letter r at a_max 1, the outputs on the twin in the plane, with a detail at the corner
  where the non-optimised input strays most and the +-mu band;
- Fig. 2.9: the airfoil's trailing edge, the same drawing, at ``optim.results.figure_a_max`` (the
  thesis's a_max 2, where it takes 1.081 s);
- Fig. 2.10: deviation and projected speed against progress, (a) letter r at a_max 1, (b) the airfoil
  at ``optim.results.figure_a_max``;
- Fig. 2.6: the ANN's prediction sigma on the optimised inputs against a_max, over the sweep
  (``optim.tradeoff.a_max``), for the letters and the airfoil
  (:func:`ddtp.optim.scores.pooled_prediction_sigma_um`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ddtp.cli import StageContext
from ddtp.config.schema import Config
from ddtp.geometry.store import load_contours
from ddtp.io import read_npz
from ddtp.model.ann import load_pair
from ddtp.names import CH2_GROUPS as GROUPS
from ddtp.names import a_max_tag as tag
from ddtp.optim.scores import pooled_prediction_sigma_um
from ddtp.plotting.chapter2 import fig_ann_sigma, fig_deviation_speed, fig_xy_detail
from ddtp.tracking import stage_run

KINDS = ("baseline", "stage1", "optimised")
MISSING = "missing: run ch2_results at optim.a_max_m_s2={:g} first (optim.tradeoff.a_max)"


def _outputs(npz: dict[str, np.ndarray], shape: str) -> dict[str, np.ndarray]:
    return {k: npz[f"{shape}/{k}/gamma"] for k in KINDS if f"{shape}/{k}/gamma" in npz}


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    oc = cfg.optim
    contours = load_contours(ctx.inp(cfg.paths.geometry))
    res_dir, figs = ctx.inp(cfg.paths.results_dir), ctx.out(cfg.paths.figures_dir)
    a1, a_fig = float(oc.results.table_a_max[0]), float(oc.results.figure_a_max)
    figure_a_max = [a1, *([a_fig] if "airfoil" in oc.results.shapes else [])]  # a_fig: the airfoil's
    data = {a: read_npz(res_dir / f"{tag(a)}.npz", MISSING.format(a)) for a in dict.fromkeys(figure_a_max)}
    written = []
    mu, rate = oc.tolerance_m, float(cfg.plant.input_rate_hz)
    if "letter_r/optimised/gamma" in data[a1]:
        c, outs = contours["letter_r"], _outputs(data[a1], "letter_r")
        title = f"letter r, a_max {a1:g} m/s², on the twin"
        fig_xy_detail(c, outs, mu, f"Fig. 2.8: {title}", figs / "fig_2_8_letter_r.png")
        fig_deviation_speed(c, outs, rate, f"Fig. 2.10a: {title}", figs / "fig_2_10a_letter_r.png")
        written += ["fig_2_8_letter_r.png", "fig_2_10a_letter_r.png"]
    if a_fig in data and "airfoil/optimised/gamma" in data[a_fig]:
        c, outs = contours["airfoil"], _outputs(data[a_fig], "airfoil")
        te = c.vertices[np.argmax(c.vertices[:, 0])]  # the trailing edge: the largest x
        title = f"airfoil, a_max {a_fig:g} m/s², on the twin"
        detail = f"Fig. 2.9: {title}; detail at the trailing edge ({te[0] * 1e3:.1f}, {te[1] * 1e3:.1f}) mm"
        fig_xy_detail(c, outs, mu, detail, figs / "fig_2_9_airfoil.png", centre_m=te)
        fig_deviation_speed(c, outs, rate, f"Fig. 2.10b: {title}", figs / "fig_2_10b_airfoil.png")
        written += ["fig_2_9_airfoil.png", "fig_2_10b_airfoil.png"]
    # Fig. 2.6 over the a_max sweep: the ANN's prediction sigma on the optimised inputs, on the twin
    models = load_pair(ctx.inp(oc.results.ann), history=cfg.model.history, rate_hz=rate)
    sweep = {
        a: read_npz(res_dir / f"{tag(a)}.npz", MISSING.format(a)) for a in sorted(float(a) for a in oc.tradeoff.a_max)
    }
    sigmas: dict[str, float] = {}
    curves: dict[str, list[float]] = {}
    for group, names in GROUPS.items():
        curves[group] = []
        for a, npz in sweep.items():
            pairs = [(npz[f"{n}/optimised/r"], npz[f"{n}/optimised/gamma"]) for n in names if f"{n}/optimised/r" in npz]
            curves[group].append(pooled_prediction_sigma_um(models, pairs))
            sigmas[f"{group}_ann_sigma_um_a_max_{a:g}"] = curves[group][-1]
    fig_ann_sigma(list(sweep), curves, oc.results.ann.rsplit("/", 1)[-1], figs / "fig_2_6_ann_sigma.png")
    written.append("fig_2_6_ann_sigma.png")
    with stage_run(cfg, ctx) as log:
        log.metrics(sigmas)  # Fig. 2.6's points
        for f in written:
            log.artifact(figs / f, "figures")
    print(f"ch2_figures: {', '.join(written)}")
    return {"figures": written}
