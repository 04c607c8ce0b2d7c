"""Stage ``twin_calibration``: the twin against the thesis's machine (:mod:`ddtp.plant.calibration`).

Measures the calibration letter at constant speed (Fig. 3.11), the letters' non-optimised curve
(Sec. 2.5), the axes' tracking errors, repeatability and coupling
(:func:`ddtp.plant.measurements.measure`), and stage 1 (2.8) on the letter at two a_max with the
identified linear model (:func:`ddtp.plant.measurements.stage1_times`); writes
``reports/twin_calibration.md`` beside the thesis, its figure and ``twin_calibration.json``, and
fails when a target is missed (``plant.calibration.fail_on_miss``).
"""

from __future__ import annotations

from typing import Any

from ddtp.cli import StageContext
from ddtp.config.schema import Config
from ddtp.errors import DataError
from ddtp.geometry.store import load_contours
from ddtp.io import write_text
from ddtp.plant.calibration import enforce, twin_checks, twin_metrics
from ddtp.plant.measurements import measure, stage1_times
from ddtp.plotting.chapter2 import fig_calibration
from ddtp.reports import load_thesis_results, render
from ddtp.sysid import LTIModel
from ddtp.tracking import publish

FIGURE = "twin_calibration.png"


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    cal = cfg.plant.calibration
    thesis = load_thesis_results(ctx.inp(cfg.paths.thesis_results))
    contours = load_contours(ctx.inp(cfg.paths.geometry))
    if cal.letter not in contours:
        raise DataError(ctx.inp(cfg.paths.geometry), f"has no contour '{cal.letter}' (plant.calibration.letter)")
    lti = LTIModel.load(ctx.inp(cfg.paths.linear_model))
    values, runs = measure(cfg.plant, cfg.optim, contours, thesis)
    values["stage1"] = stage1_times(contours[cal.letter], lti, cfg.optim, cfg.plant, cal.a_max_pair)
    checks = twin_checks(values, cal, thesis)
    values["checks"] = {c.name: c.holds for c in checks}
    fig = ctx.out(cfg.paths.figures_dir) / FIGURE
    fig_calibration(contours[cal.letter], runs, fig)
    md = ctx.out(cfg.paths.reports_dir) / "twin_calibration.md"
    lt = values["letters"]
    text = render(
        "twin_calibration.md.j2",
        profile=cfg.profile_name,
        fail_on_miss=cal.fail_on_miss,
        checks=[c.row() for c in checks],
        letters=lt,
        curve=[{"T [s]": t, "pooled L2 [µm]": v} for t, v in zip(lt["T_grid_s"], lt["L2_um"])],
        figure=FIGURE,
    )
    write_text(md, text)
    publish(cfg, ctx, values, artifacts={None: md, "figures": fig}, logged=twin_metrics(values))
    print(f"twin_calibration: {sum(c.holds for c in checks)} of {len(checks)} targets hold")
    enforce("twin_calibration", checks, cal.fail_on_miss)
    return values
