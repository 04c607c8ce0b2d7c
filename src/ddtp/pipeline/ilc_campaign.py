"""Stage ``ilc_campaign``: one OB-ILC campaign of Sec. 3.5 / 3.6 (``ilc.campaign``).

A grid of runs, gradient models x initialisations (from ``ilc_inits``) x step-size rates c, each of
``iterations`` SQP steps (Algorithm 1) once per seed of the process noise (``ilc.seeds``), on the process
``nl2`` (NL2 plus a non-repeating disturbance: the thesis's simulations) or ``twin`` (its experiments):
:mod:`ddtp.ilc.campaign`.  Without its own ``c`` list a campaign uses ``ilc.settings.c`` (``-m
ilc.settings.c=0.2,0.5,0.9`` sweeps it).  Each run on each seed is an MLflow child run, ``rms_um`` per
iteration.  Writes ``<ilc_dir>/<campaign>.npz`` and ``<metrics_dir>/ilc_<campaign>.json``
(:mod:`ddtp.ilc.summary`); a run whose QP fails ends with that status, the trials before it kept.
"""

from __future__ import annotations

from functools import partial
from typing import Any

from ddtp.cli import StageContext, config_group
from ddtp.config.schema import Config
from ddtp.ilc import ModelProcess, TwinProcess
from ddtp.ilc.campaign import campaign_jobs, campaign_plan, read_starts, run_jobs
from ddtp.ilc.gradients import ANNGradient, from_specs
from ddtp.ilc.summary import campaign_metrics, seed_runs, summarise_campaign, write_campaign
from ddtp.io import write_json
from ddtp.model.ann import load_pair
from ddtp.plant import StageTwin
from ddtp.tracking import stage_run


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    ic = cfg.ilc
    name = ic.campaign
    camp = ic.campaigns[name]
    starts = read_starts(ctx.inp(cfg.paths.ilc_dir) / "inits.npz", camp.duration, camp.inits, writer="ilc_inits")
    rate = float(cfg.plant.input_rate_hz)
    with config_group("ilc.gradients"):
        models = from_specs(ic.gradients, camp.gradients, rate, ctx.root)
    pc = ic.processes[camp.process]
    if camp.process == "twin":
        make_process: Any = partial(TwinProcess, StageTwin(cfg.plant))
    else:
        assert pc.model is not None and pc.disturbance_um is not None
        truth = ANNGradient(load_pair(ctx.inp(pc.model), rate_hz=rate), name="NL2")
        make_process = partial(ModelProcess, truth.predict, pc.disturbance_um * 1e-6)
    plan = campaign_plan(camp.gradients, camp.inits, list(camp.c) or [ic.settings.c])
    seeds = list(ic.seeds)
    jobs = campaign_jobs(plan, seeds, starts, models, ic.settings, camp.iterations, make_process, pc.seed)
    results = run_jobs(jobs, cfg.workers)
    summary, arrays = summarise_campaign(name, camp.process, camp.duration, seeds, plan, models, starts, results)
    with stage_run(cfg, ctx, {"campaign": name, "seeds": len(seeds)}) as log:
        for label, tags, res in seed_runs(plan, seeds, results):
            with log.child(label, {**tags, "process": camp.process, "campaign": name}) as child:
                for it, rms in enumerate(res.rms_um):
                    child.metrics({"rms_um": rms}, step=it)
                child.metrics(res.metrics())
        write_campaign(ctx.out(cfg.paths.ilc_dir) / f"{name}.npz", summary, arrays)
        mpath = ctx.out(cfg.paths.metrics_dir) / f"ilc_{name}.json"
        write_json(mpath, summary)
        headline = campaign_metrics(summary)
        log.metrics(headline)
        log.artifact(mpath)
    print(
        f"{mpath.name}: {headline['runs']} runs x {len(seeds)} seeds, best rms after {headline['best_rms_after_um']:.1f} um"
    )
    return summary
