"""Stage ``ilc_inits``: the targets Xi and initial inputs u_0 of the Chapter 3 campaigns.

For each duration T (``ilc.durations_s``) that a campaign uses, the initialisations its campaigns
name (``constant_speed``, ``stage1``, ``stage2_<name>`` with the network ``ilc.inits.stage2.<name>``),
as :mod:`ddtp.ilc.inits` makes them (stage 1's a_max by bisection over ``ilc.inits.a_max_bracket``).

Writes ``<ilc_dir>/inits.npz`` (``<duration>/<init>/target`` and ``/u0``) and
``<metrics_dir>/ilc_inits.json`` (the a_max found, T_1, the stretch, solver statuses).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ddtp.cli import StageContext
from ddtp.config.schema import Config
from ddtp.errors import ConfigError, DataError
from ddtp.geometry.store import load_contours
from ddtp.ilc.inits import initial_inputs, needed_inits, stage2_networks
from ddtp.ilc.settings import grid_duration
from ddtp.io import write_json, write_npz
from ddtp.model.ann import load_pair
from ddtp.optim.stage1 import DurationUnreachable
from ddtp.sysid import LTIModel
from ddtp.tracking import stage_run


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    ic = cfg.ilc
    contours = load_contours(ctx.inp(cfg.paths.geometry))
    if ic.shape not in contours:
        raise DataError(ctx.inp(cfg.paths.geometry), f"holds no contour named {ic.shape!r} (ilc.shape)")
    lti = LTIModel.load(ctx.inp(cfg.paths.linear_model))
    rate = float(cfg.plant.input_rate_hz)
    needs = needed_inits(ic.campaigns.values())
    nets = stage2_networks(i for inits in needs.values() for i in inits)
    stage2 = {n: load_pair(ctx.inp(ic.inits.stage2[n]), rate_hz=rate) for n in nets}
    arrays: dict[str, np.ndarray] = {}
    metrics: dict[str, Any] = {"shape": ic.shape, "durations": {}}
    for dname, inits in needs.items():
        duration = grid_duration(ic.durations_s[dname], rate)
        try:
            got, info = initial_inputs(
                contours[ic.shape],
                lti,
                duration,
                inits,
                cfg.optim,
                cfg.plant,
                ic.settings,
                ic.inits.a_max_bracket,
                ic.inits.search_iterations,
                stage2,
                log=print,
            )
        except DurationUnreachable as exc:
            raise ConfigError(
                "ilc.durations_s", f"{exc} (ilc.inits.a_max_bracket): raise the bracket or the duration"
            ) from exc
        arrays.update({f"{dname}/{k}": v for k, v in got.items()})
        metrics["durations"][dname] = info
        print(f"{dname}: T {duration:.4f} s, N {info['samples']}, inits {inits}")
    write_npz(ctx.out(cfg.paths.ilc_dir) / "inits.npz", **arrays)
    mpath = ctx.out(cfg.paths.metrics_dir) / "ilc_inits.json"
    write_json(mpath, metrics)
    with stage_run(cfg, ctx) as log:
        for dname, info in metrics["durations"].items():
            if "a_max_m_s2" in info:
                log.metrics({f"{dname}_a_max": info["a_max_m_s2"], f"{dname}_stretch": info["stretch"]})
        log.artifact(mpath)
    return metrics
