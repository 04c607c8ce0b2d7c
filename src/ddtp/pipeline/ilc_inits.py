"""Stage ``ilc_inits``: the targets Xi and initial inputs u_0 of the Chapter 3 campaigns.

For each duration T (``ilc.durations_s``) that a campaign uses, the initialisations its campaigns
name (``constant_speed``, ``stage1``, ``stage2_<name>`` with the network ``ilc.inits.stage2.<name>``),
as :mod:`ddtp.ilc.inits` makes them (stage 1's a_max by bisection over ``ilc.inits.a_max_bracket``).

Writes ``<ilc_dir>/inits.npz`` (``<duration>/<init>/target`` and ``/u0``) and
``<metrics_dir>/ilc_inits.json`` (the a_max found, T_1, the stretch, solver statuses).
"""

from __future__ import annotations

from typing import Any

from ddtp.cli import StageContext
from ddtp.config.schema import Config
from ddtp.errors import ConfigError, DataError
from ddtp.geometry.store import load_contours
from ddtp.ilc.inits import campaign_inits, needed_inits, search_metrics, stage2_networks
from ddtp.io import write_npz
from ddtp.model.ann import load_pair
from ddtp.optim.stage1 import DurationUnreachable
from ddtp.sysid import LTIModel
from ddtp.tracking import publish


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
    try:
        arrays, durations = campaign_inits(
            contours[ic.shape],
            lti,
            ic.durations_s,
            needs,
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
    write_npz(ctx.out(cfg.paths.ilc_dir) / "inits.npz", **arrays)
    metrics = {"shape": ic.shape, "durations": durations}
    publish(cfg, ctx, metrics, logged=search_metrics(durations))
    return metrics
