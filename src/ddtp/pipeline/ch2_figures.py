"""Stage ``ch2_figures``: the figures of Sec. 2.5 drawn from the ``ch2_results`` traces.

Figs 2.8 and 2.10a (letter r at the first ``optim.results.table_a_max``), 2.9 and 2.10b (the airfoil
at ``optim.results.figure_a_max``, where it is a test shape) with
:func:`ddtp.plotting.chapter2.figs_on_the_twin`, and Fig. 2.6: the ANN's prediction σ on the
optimised inputs against a_max over the sweep ``optim.tradeoff.a_max``
(:func:`ddtp.optim.scores.ann_sigma_curves`).
"""

from __future__ import annotations

from typing import Any

from ddtp.cli import StageContext
from ddtp.config.schema import Config
from ddtp.geometry.store import load_contours
from ddtp.model.ann import load_pair
from ddtp.names import CH2_GROUPS
from ddtp.optim.scores import ann_sigma_curves, load_results
from ddtp.plotting.chapter2 import fig_ann_sigma, figs_on_the_twin
from ddtp.tracking import publish


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    oc, rate = cfg.optim, float(cfg.plant.input_rate_hz)
    contours = load_contours(ctx.inp(cfg.paths.geometry))
    figs = ctx.out(cfg.paths.figures_dir)
    a1, a_fig = float(oc.results.table_a_max[0]), float(oc.results.figure_a_max)
    figure_a_max = [a1, *([a_fig] if "airfoil" in oc.results.shapes else [])]  # a_fig: the airfoil's
    sweep = sorted({float(a) for a in oc.tradeoff.a_max})
    data = load_results(ctx.inp(cfg.paths.results_dir), figure_a_max + sweep)
    airfoil = data[a_fig] if a_fig in figure_a_max else {}
    written = figs_on_the_twin(contours, data[a1], a1, airfoil, a_fig, oc.tolerance_m, rate, figs)
    models = load_pair(ctx.inp(oc.results.ann), history=cfg.model.history, rate_hz=rate)
    curves = ann_sigma_curves(models, {a: data[a] for a in sweep}, CH2_GROUPS)
    fig_ann_sigma(sweep, curves, oc.results.ann.rsplit("/", 1)[-1], figs / "fig_2_6_ann_sigma.png")
    written.append("fig_2_6_ann_sigma.png")
    sigmas = {f"{g}_ann_sigma_um_a_max_{a:g}": s for g, ys in curves.items() for a, s in zip(sweep, ys)}
    publish(cfg, ctx, artifacts={"figures": [figs / f for f in written]}, logged=sigmas)  # Fig. 2.6's points
    print(f"ch2_figures: {', '.join(written)}")
    return {"figures": written}
