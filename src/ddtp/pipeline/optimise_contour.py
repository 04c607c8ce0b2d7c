"""Command ``optimise_contour``: the two-stage method on a user's own part, in one command.

    python stages/optimise_contour.py contour.path=part.csv [optim.a_max_m_s2=2] [contour.units=mm]

reads and validates the contour (:mod:`ddtp.geometry.user_contour`), places it in the workspace,
runs stage 1 and stage 2 (:mod:`ddtp.optim.two_stage`) and writes, under
``<contour.output_dir>/<name>/``:

- ``reference.csv``: the input trajectory r at the machine's input rate, ready to feed it
  (t_s, r_x_m, r_y_m), with the held tail; plus the models' predicted output and its distance
  to the contour (gamma_x_m, gamma_y_m, predicted_deviation_m);
- ``summary.json``: the trajectory time, the solvers' statuses and times, the predicted
  deviation norms (2.11), and, with ``contour.run_on_twin``, the norms measured on the stage
  twin for the optimised input and for the constant-speed baseline of the same duration.

Everything is checked before anything is written: the file, the geometry, the placement, a_max
against the machine's limit, the models' rate and history.  A failed or unconverged solve is
reported in the summary and on stderr; its reference is still written, marked as such.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import numpy as np

from ddtp.cli import StageContext
from ddtp.config.schema import Config
from ddtp.errors import ConfigError, DataError, GeometryError
from ddtp.geometry.contour import Contour, deviation_norms
from ddtp.geometry.user_contour import load_user_contour
from ddtp.io import write_json
from ddtp.model.ann import AxisANN, load_pair
from ddtp.optim.evaluation import twin_against_baseline
from ddtp.optim.two_stage import check_limits, optimise, predicted_output, workspace_of, write_reference
from ddtp.plant import StageTwin
from ddtp.sysid import LTIModel
from ddtp.tracking import stage_run


def load_models(cfg: Config, ctx: StageContext) -> tuple[AxisANN, AxisANN] | None:
    """The ANN pair named by ``contour.ann``, checked against the model config and the rate."""
    if not cfg.contour.ann:
        return None
    folder = ctx.inp(cfg.contour.ann)
    return load_pair(folder, history=cfg.model.history, rate_hz=float(cfg.plant.input_rate_hz))


def load_part(cfg: Config, ctx: StageContext) -> Contour:
    """The user's part, read, validated and placed (:func:`load_user_contour`): what is wrong with the
    part names its file, a placement that leaves the workspace names ``contour.centre_m``."""
    c = cfg.contour
    path = ctx.inp(c.path) if not Path(c.path).is_absolute() else Path(c.path)
    args = {"units": c.units, "closed": c.closed, "margin_m": c.margin_m}
    try:
        part = load_user_contour(path, workspace_of(cfg.plant), **args)  # the part itself, centred
    except GeometryError as exc:
        raise DataError(path, str(exc).removeprefix(f"file '{path}': ")) from exc
    if c.centre_m is None:
        return part
    try:
        return load_user_contour(path, workspace_of(cfg.plant), centre_m=tuple(c.centre_m), **args)
    except GeometryError as exc:
        raise ConfigError("contour.centre_m", str(exc)) from exc


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    c = cfg.contour
    if not c.path:
        raise ConfigError("contour.path", "name the part's contour file: contour.path=part.csv (or .svg)")
    check_limits(cfg.optim, cfg.plant)
    contour = load_part(cfg, ctx)
    lti = LTIModel.load(ctx.inp(c.linear_model))
    models = load_models(cfg, ctx)
    res = optimise(contour, lti, models, cfg.optim, cfg.plant)
    rate = res.rate_hz
    gamma = predicted_output(res.r_m, rate, models, lti)
    summary: dict[str, Any] = {
        "contour": contour.name,
        "length_m": contour.length,
        "a_max_m_s2": cfg.optim.a_max_m_s2,
        "tolerance_m": cfg.optim.tolerance_m,
        "rate_hz": rate,
        "settle_s": res.settle / rate,
        **res.summary(),
        "predicted_um": deviation_norms(contour, gamma).as_um(),
        "model": c.ann or "linear (stage 1 only)",
    }
    if c.run_on_twin:
        summary.update(twin_against_baseline(res, StageTwin(cfg.plant), np.random.default_rng(c.seed)))
        if "baseline_refused" in summary:
            print(f"warning: no twin baseline to compare with: {summary['baseline_refused']}", file=sys.stderr)
    out_dir = ctx.out(c.output_dir) / contour.name
    out_dir.mkdir(parents=True, exist_ok=True)
    write_reference(out_dir / "reference.csv", res, gamma)
    write_json(out_dir / "summary.json", summary)
    with stage_run(cfg, ctx, {"contour": contour.name}) as log:
        log.metrics({"duration_s": res.duration_s, **{f"predicted_{k}": v for k, v in summary["predicted_um"].items()}})
        if "twin_um" in summary:
            log.metrics({f"twin_{k}": v for k, v in summary["twin_um"]["optimised"].items()})
        log.artifact(out_dir / "reference.csv")
        log.artifact(out_dir / "summary.json")
    line = f"{contour.name}: T = {res.duration_s:.3f} s, predicted L2 {summary['predicted_um']['L2_um']:.1f} um"
    if "twin_um" in summary:
        baseline = summary["twin_um"]["baseline"]
        line += f", twin L2 {summary['twin_um']['optimised']['L2_um']:.1f} um " + (
            f"(baseline {baseline['L2_um']:.1f} um)" if baseline else "(baseline refused by the machine)"
        )
    print(f"{line}; wrote {out_dir}/reference.csv")
    if not res.success:
        print(
            f"warning: the solve did not converge: stage 1 {res.stage1.status}"
            f"{'; stage 2 ' + res.stage2.status + ' (' + res.stage2.message + ')' if res.stage2 else ''}",
            file=sys.stderr,
        )
    if not (out_dir / "reference.csv").is_file():
        raise DataError(out_dir, "reference.csv was not written")
    return summary
