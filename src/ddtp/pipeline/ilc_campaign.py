"""Stage ``ilc_campaign``: one OB-ILC campaign of Sec. 3.5 / 3.6 (``ilc.campaign``).

A campaign is a grid of runs: gradient models x initialisations x step-size rates c, on one
process (``nl2``: the network NL2 plus a non-repeating disturbance, the thesis's simulations;
``twin``: the stage twin, its "experiments").  Every run starts from the initial input of
``ilc_inits`` and takes ``iterations`` SQP steps (Algorithm 1), once per seed (``ilc.seeds``: the
process's noise streams, shared by the campaign's runs; :mod:`ddtp.ilc.campaign`).  Each run is an
MLflow child run per seed of the stage's run, with ``rms_um`` logged per iteration (the convergence
curve in the UI).  A campaign without its own ``c`` list uses ``ilc.settings.c``, so that
``python stages/ilc_campaign.py -m ilc.campaign=sim_models ilc.settings.c=0.2,0.5,0.9`` sweeps it.

Writes ``<ilc_dir>/<campaign>.npz`` and ``<metrics_dir>/ilc_<campaign>.json`` (:mod:`ddtp.ilc.summary`).
A run whose QP fails ends with that status; the runs and trials before it stay in both files.
"""

from __future__ import annotations

from typing import Any

from ddtp.cli import StageContext, config_group
from ddtp.config.schema import Config
from ddtp.errors import DataError
from ddtp.ilc import ModelProcess, TwinProcess
from ddtp.ilc.campaign import campaign_jobs, campaign_plan, run_jobs
from ddtp.ilc.gradients import ANNGradient, from_spec
from ddtp.ilc.summary import summarise_campaign, write_campaign
from ddtp.io import read_npz, write_json
from ddtp.model.ann import load_pair
from ddtp.names import ilc_run_label as run_label
from ddtp.plant import StageTwin
from ddtp.tracking import stage_run


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    ic = cfg.ilc
    name = ic.campaign
    camp = ic.campaigns[name]
    ipath = ctx.inp(cfg.paths.ilc_dir) / "inits.npz"
    inits = read_npz(ipath, "missing (expected the initial inputs written by the ilc_inits stage)")
    for i in camp.inits:
        if f"{camp.duration}/{i}/u0" not in inits:
            raise DataError(ipath, f"holds no initial input {camp.duration}/{i} (rerun ilc_inits for this campaign)")
    rate = float(cfg.plant.input_rate_hz)
    models = {}
    for g in camp.gradients:
        with config_group(f"ilc.gradients.{g}"):
            models[g] = from_spec(ic.gradients[g], rate, ctx.root)
    pc = ic.processes[camp.process]
    if camp.process == "twin":
        twin = StageTwin(cfg.plant)
        make_process: Any = lambda rng: TwinProcess(twin, rng)  # noqa: E731
    else:
        assert pc.model is not None and pc.disturbance_um is not None
        truth = ANNGradient(load_pair(ctx.inp(pc.model), rate_hz=rate), name="NL2")
        make_process = lambda rng: ModelProcess(truth.predict, pc.disturbance_um * 1e-6, rng)  # noqa: E731
    plan = campaign_plan(camp.gradients, camp.inits, list(camp.c) or [ic.settings.c])
    seeds = list(ic.seeds)
    starts = {i: (inits[f"{camp.duration}/{i}/target"], inits[f"{camp.duration}/{i}/u0"]) for i in camp.inits}
    jobs = campaign_jobs(plan, seeds, starts, models, ic.settings, camp.iterations, make_process, pc.seed)
    results = run_jobs(jobs, cfg.workers)
    summary, arrays = summarise_campaign(
        name,
        camp.process,
        camp.duration,
        seeds,
        plan,
        {g: m.name for g, m in models.items()},
        [starts[i][0] for _, i, _ in plan],
        results,
    )
    with stage_run(cfg, ctx, {"campaign": name, "seeds": len(seeds)}) as log:
        for j, (g, i, c) in enumerate(plan):
            for k, s in enumerate(seeds):
                res = results[k * len(plan) + j]
                tags = {"gradient": g, "init": i, "c": c, "seed": s, "process": camp.process, "campaign": name}
                with log.child(f"{run_label(g, i, c)}/seed{s}", tags) as child:
                    for it, rms in enumerate(res.rms_um):
                        child.metrics({"rms_um": rms}, step=it)
                    child.metrics(
                        {"rms_before_um": res.rms_um[0], "rms_after_um": res.rms_um[-1], "reduction": res.reduction}
                    )
                print(
                    f"{name} {run_label(g, i, c)} seed {s}: rms {res.rms_um[0]:.1f} -> {res.rms_um[-1]:.1f} um in "
                    f"{len(res.rms_um) - 1} iterations ({res.status}), {res.wall_s:.1f} s"
                )
        write_campaign(ctx.out(cfg.paths.ilc_dir) / f"{name}.npz", summary, arrays)
        mpath = ctx.out(cfg.paths.metrics_dir) / f"ilc_{name}.json"
        write_json(mpath, summary)
        runs = summary["runs"].values()
        log.metrics(
            {
                "runs": len(runs),
                "best_rms_after_um": min(r["rms_after_um"] for r in runs),
                "worst_rms_after_um": max(r["rms_after_um"] for r in runs),
            }
        )
        log.artifact(mpath)
    return summary
