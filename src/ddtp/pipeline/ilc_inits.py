"""Stage ``ilc_inits``: the targets Xi and initial inputs u_0 of the Chapter 3 campaigns.

For each duration T (``ilc.durations_s``; N = T rate + 1 samples) that a campaign uses:

- ``constant_speed``: Xi = the letter traced at constant path speed in T (the non-optimised
  case), u_0 = Xi projected onto the machine's input limits (as Chapter 2's baseline);
- ``stage1``: stage 1 (2.8) at the a_max whose time-optimal T_1 is just below T (bisection in
  log a_max over ``ilc.inits.a_max_bracket``), with the input's acceleration limited to the
  ILC's a_max of (3.12e) (Chapter 2's stage 1 allows the machine's 39 m/s^2: its time law then
  asks for up to 20 m/s^2 of input acceleration, which no iterate of (3.12) may use), its time law stretched by T / T_1 (<= 1 %
  after the search) so that it lasts exactly T; Xi = the surrogate target (2.9) on that time
  law (the projection of the optimal-time trajectory onto the path, Sec. 3.6) and u_0 = stage 1's
  input resampled;
- ``stage2_<name>``: stage 2 (2.10) from there with the network ``ilc.inits.stage2.<name>``
  (NL1 or NL2), same Xi.

Writes ``<ilc_dir>/inits.npz`` (``<duration>/<init>/target`` and ``/u0``) and
``<metrics_dir>/ilc_inits.json`` (the a_max found, T_1, the stretch, solver statuses).
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any

import numpy as np

from ddtp.cli import StageContext
from ddtp.config.schema import Config
from ddtp.errors import ConfigError, DataError
from ddtp.geometry.references import constant_speed
from ddtp.geometry.store import load_contours
from ddtp.io import atomic_path, write_json
from ddtp.model.ann import load_pair
from ddtp.optim.stage1 import DurationUnreachable, Stage1Result, a_max_for_duration, solve_stage1, surrogate_target
from ddtp.optim.stage2 import solve_stage2
from ddtp.optim.two_stage import project_input, stage1_input, stage1_problem, stage2_problem
from ddtp.pipeline.ilc_common import INITS_FILE, needed_inits
from ddtp.sysid import LTIModel
from ddtp.tracking import stage_run


def samples_of(duration_s: float, rate: float) -> int:
    return int(round(duration_s * rate)) + 1


def optim_for_ilc(cfg: Config, a_max: float) -> Any:
    """conf/optim with this a_max and the input's acceleration limited to the ILC's a_max (3.12e)."""
    return dataclasses.replace(
        cfg.optim, a_max_m_s2=a_max, input_limit_margin=cfg.ilc.settings.a_max_m_s2 / cfg.plant.limits.a_abs_max_m_s2
    )


def stage1_at(cfg: Config, contour: Any, lti: LTIModel, a_max: float) -> Stage1Result:
    oc = optim_for_ilc(cfg, a_max)
    return solve_stage1(stage1_problem(contour, lti, oc, cfg.plant))


def search_a_max(
    cfg: Config, contour: Any, lti: LTIModel, duration: float
) -> tuple[float, Stage1Result, list[dict[str, float]]]:
    """Stage 1 at the a_max whose T_1 is just below ``duration`` (``ilc.inits``)."""

    def solve(a: float) -> Stage1Result:
        r = stage1_at(cfg, contour, lti, a)
        print(f"  stage 1 at a_max {a:.4f}: T {r.duration_s:.4f} s ({r.status})")
        return r

    try:
        a_max, best, trace = a_max_for_duration(
            solve, duration, cfg.ilc.inits.a_max_bracket, cfg.ilc.inits.search_iterations
        )
    except DurationUnreachable as exc:
        raise ConfigError(
            "ilc.durations_s", f"{exc} (ilc.inits.a_max_bracket): raise the bracket or the duration"
        ) from exc
    return a_max, best, [{"a_max": a, "T_s": r.duration_s, "success": float(r.success)} for a, r in trace]


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    ic = cfg.ilc
    contours = load_contours(ctx.inp(cfg.paths.geometry))
    if ic.shape not in contours:
        raise DataError(ctx.inp(cfg.paths.geometry), f"holds no contour named {ic.shape!r} (ilc.shape)")
    contour = contours[ic.shape]
    lti = LTIModel.load(ctx.inp(cfg.paths.linear_model))
    rate = float(cfg.plant.input_rate_hz)
    needs = needed_inits(cfg)
    arrays: dict[str, np.ndarray] = {}
    metrics: dict[str, Any] = {"shape": ic.shape, "durations": {}}
    for dname, inits in needs.items():
        duration = (samples_of(ic.durations_s[dname], rate) - 1) / rate
        n = samples_of(duration, rate)
        info: dict[str, Any] = {"duration_s": duration, "samples": n, "inits": {}}
        if "constant_speed" in inits:
            xi = constant_speed(contour, duration, rate)
            arrays[f"{dname}/constant_speed/target"] = xi
            arrays[f"{dname}/constant_speed/u0"] = project_input(xi, rate, cfg.optim, cfg.plant)
        optimised = [i for i in inits if i != "constant_speed"]
        if optimised:
            t0 = time.perf_counter()
            a_max, res1, trace = search_a_max(cfg, contour, lti, duration)
            res = res1.stretched(duration)
            xi_bar = surrogate_target(contour, res, rate, samples=n)
            assert len(xi_bar) == n, (len(xi_bar), n)
            oc = optim_for_ilc(cfg, a_max)
            r1 = stage1_input(res, n, oc, cfg.plant)
            info.update(
                {
                    "a_max_m_s2": a_max,
                    "stage1_T_s": res1.duration_s,
                    "stretch": duration / res1.duration_s,
                    "stage1_status": res1.status,
                    "search": trace,
                    "stage1_search_s": time.perf_counter() - t0,
                }
            )
            for init in optimised:
                arrays[f"{dname}/{init}/target"] = xi_bar
                if init == "stage1":
                    arrays[f"{dname}/stage1/u0"] = r1
                    continue
                name = init.removeprefix("stage2_")
                models = load_pair(ctx.inp(ic.inits.stage2[name]), rate_hz=rate)
                res2 = solve_stage2(stage2_problem(xi_bar, r1, models, oc, cfg.plant), oc.stage2)
                arrays[f"{dname}/{init}/u0"] = res2.r_m
                info["inits"][init] = {"status": [a.status for a in res2.axes], "solve_s": res2.stats["solve_s"]}
                print(f"{dname}: stage 2 with {name}: {[a.status for a in res2.axes]}, {res2.stats['solve_s']:.1f} s")
        metrics["durations"][dname] = info
        print(f"{dname}: T {duration:.4f} s, N {n}, inits {inits}")
    out = ctx.out(cfg.paths.ilc_dir) / INITS_FILE
    out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(out) as tmp:
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, **arrays)
    write_json(ctx.out(cfg.paths.metrics_dir) / "ilc_inits.json", metrics)
    with stage_run(cfg, ctx) as log:
        for dname, info in metrics["durations"].items():
            if "a_max_m_s2" in info:
                log.metrics({f"{dname}_a_max": info["a_max_m_s2"], f"{dname}_stretch": info["stretch"]})
        log.artifact(ctx.out(cfg.paths.metrics_dir) / "ilc_inits.json")
    return metrics
