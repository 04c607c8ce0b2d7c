"""Stage ``ilc_campaign``: one OB-ILC campaign of Sec. 3.5 / 3.6 (``ilc.campaign``).

A campaign is a grid of runs: gradient models x initialisations x step-size rates c, on one
process (``nl2``: the network NL2 plus a non-repeating disturbance, the thesis's simulations;
``twin``: the stage twin, its "experiments").  Every run starts from the initial input of
``ilc_inits`` and takes ``iterations`` SQP steps (Algorithm 1).  Each run is an MLflow child run
per seed (``ilc.seeds``: the process's noise streams, shared by the campaign's runs) of the
stage's run, with ``rms_um`` logged per iteration (the convergence curve in the UI).
A campaign without its own ``c`` list uses ``ilc.settings.c``, so that
``python stages/ilc_campaign.py -m ilc.campaign=sim_models ilc.settings.c=0.2,0.5,0.9`` sweeps it.

Writes ``<ilc_dir>/<campaign>.npz`` (rms per seed and trial, the first seed's first and last input
and output, target, and the summary as JSON) and ``<metrics_dir>/ilc_<campaign>.json`` (the same
summary: per run the rms per trial as mean and sd over the seeds, before and after, reduction,
status, timings, and each seed's own curve).
A run whose QP fails ends with that status; the runs and trials before it stay in both files.
"""

from __future__ import annotations

import dataclasses
import json
from typing import Any

import numpy as np

from ddtp.cli import StageContext
from ddtp.config.schema import Config
from ddtp.errors import DataError
from ddtp.ilc import ModelProcess, TwinProcess
from ddtp.ilc.campaign import ILCJob, run_jobs
from ddtp.ilc.gradients import ANNGradient
from ddtp.ilc.seeds import combined_status, sample_sd, summarise
from ddtp.io import atomic_path, write_json
from ddtp.model.ann import load_pair
from ddtp.names import ilc_run_label as run_label
from ddtp.pipeline.ilc_common import INITS_FILE, gradient_model, load_inits
from ddtp.plant import StageTwin
from ddtp.tracking import stage_run


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    ic = cfg.ilc
    name = ic.campaign
    camp = ic.campaigns[name]
    inits = load_inits(ctx.inp(cfg.paths.ilc_dir) / INITS_FILE)
    for init_name in camp.inits:
        if f"{camp.duration}/{init_name}/u0" not in inits:
            raise DataError(
                ctx.inp(cfg.paths.ilc_dir) / INITS_FILE,
                f"holds no initial input {camp.duration}/{init_name} (rerun ilc_inits for this campaign)",
            )
    rate = float(cfg.plant.input_rate_hz)
    models = {g: gradient_model(cfg, ctx.root, g) for g in camp.gradients}
    pc = ic.processes[camp.process]
    if camp.process == "twin":
        twin = StageTwin(cfg.plant)
        make_process: Any = lambda rng: TwinProcess(twin, rng)  # noqa: E731
    else:
        assert pc.model is not None and pc.disturbance_um is not None
        truth = ANNGradient(load_pair(ctx.inp(pc.model), rate_hz=rate), name="NL2")
        make_process = lambda rng: ModelProcess(truth.predict, pc.disturbance_um * 1e-6, rng)  # noqa: E731
    c_values = list(camp.c) or [ic.settings.c]
    plan = [(g, init_name, c) for g in camp.gradients for init_name in camp.inits for c in c_values]
    # every run once per seed s; seed s is one noise stream (the child s of the process's seed), the same
    # for every run of the plan, so that runs are compared on the same draws (ddtp.ilc.seeds)
    seeds = list(ic.seeds)
    jobs = [
        ILCJob(
            inits[f"{camp.duration}/{i}/target"],
            inits[f"{camp.duration}/{i}/u0"],
            models[g],
            dataclasses.replace(ic.settings, c=c, max_iterations=camp.iterations),
            make_process(np.random.default_rng(np.random.SeedSequence(pc.seed, spawn_key=(s,)))),
            camp.iterations,
        )
        for s in seeds
        for (g, i, c) in plan
    ]
    results = run_jobs(jobs, cfg.workers)
    arrays: dict[str, np.ndarray] = {}
    runs: dict[str, Any] = {}
    with stage_run(cfg, ctx, {"campaign": name, "seeds": len(seeds)}) as log:
        for j, (g, init_name, c) in enumerate(plan):
            label = run_label(g, init_name, c)
            arrays[f"{init_name}/target"] = jobs[j].target
            per_seed = []
            for k, s in enumerate(seeds):
                res = results[k * len(plan) + j]
                with log.child(
                    f"{label}/seed{s}",
                    {"gradient": g, "init": init_name, "c": c, "seed": s, "process": camp.process, "campaign": name},
                ) as child:
                    for it, rms in enumerate(res.rms_um):
                        child.metrics({"rms_um": rms}, step=it)
                    child.metrics(
                        {"rms_before_um": res.rms_um[0], "rms_after_um": res.rms_um[-1], "reduction": res.reduction}
                    )
                per_seed.append(
                    {
                        "seed": s,
                        "rms_um": res.rms_um,
                        "status": res.status,
                        "message": res.message,
                        "wall_s": res.wall_s,
                    }
                )
                print(
                    f"{name} {label} seed {s}: rms {res.rms_um[0]:.1f} -> {res.rms_um[-1]:.1f} um in "
                    f"{len(res.rms_um) - 1} iterations ({res.status}), {res.wall_s:.1f} s"
                )
            mine = [results[k * len(plan) + j] for k in range(len(seeds))]
            recs = [r for res in mine for r in res.records]
            over = summarise([res.rms_um for res in mine])
            before, after = over.at(0), over.at(None)
            runs[label] = {
                "gradient": models[g].name,
                "init": init_name,
                "c": c,
                "seeds": seeds,
                "status": combined_status([res.status for res in mine]),
                "message": "; ".join(f"seed {p['seed']}: {p['message']}" for p in per_seed if p["message"]),
                "rms_um": over.mean.tolist(),  # mean over the seeds, per trial
                "rms_sd_um": over.sd.tolist(),
                "rms_before_um": float(before.mean()),
                "rms_before_sd_um": sample_sd(before),
                "rms_after_um": float(after.mean()),
                "rms_after_sd_um": sample_sd(after),
                "reduction": float(before.mean() / after.mean()),
                "trials": int(over.rms.shape[1]),
                "wall_s": float(np.median([res.wall_s for res in mine])),
                "jacobian_s_median": float(np.median([r.jacobian_s for r in recs])) if recs else None,
                "qp_s_median": float(np.median([r.qp_s for r in recs])) if recs else None,
                "qp_iterations_median": float(np.median([r.qp_iterations for r in recs])) if recs else None,
                "step_s_median": float(np.median([r.jacobian_s + r.qp_s for r in recs])) if recs else None,
                "qp_inaccurate": sum("inaccurate" in r.message for r in recs),
                "per_seed": per_seed,
            }
            # the rms of every seed (NaN past a seed's last trial); the inputs and outputs of the first seed
            arrays[f"{label}/rms_um"] = over.rms
            first = mine[0]
            assert first.first is not None and first.last is not None
            arrays[f"{label}/u_first"], arrays[f"{label}/y_first"] = first.first
            arrays[f"{label}/u_last"], arrays[f"{label}/y_last"] = first.last
        metrics = {
            "campaign": name,
            "process": camp.process,
            "duration": camp.duration,
            "samples": int(len(next(iter(arrays.values())))),
            "seeds": seeds,
            "runs": runs,
        }
        arrays["summary_json"] = np.array(json.dumps(metrics))
        out = ctx.out(cfg.paths.ilc_dir) / f"{name}.npz"
        out.parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(out) as tmp:
            with open(tmp, "wb") as fh:
                np.savez_compressed(fh, **arrays)
        mpath = ctx.out(cfg.paths.metrics_dir) / f"ilc_{name}.json"
        write_json(mpath, metrics)
        log.metrics(
            {
                "runs": len(runs),
                "best_rms_after_um": min(r["rms_after_um"] for r in runs.values()),
                "worst_rms_after_um": max(r["rms_after_um"] for r in runs.values()),
            }
        )
        log.artifact(mpath)
    return metrics
