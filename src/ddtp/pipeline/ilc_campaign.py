"""Stage ``ilc_campaign``: one OB-ILC campaign of Sec. 3.5 / 3.6 (``ilc.campaign``).

A campaign is a grid of runs: gradient models x initialisations x step-size rates c, on one
process (``nl2``: the network NL2 plus a non-repeating disturbance, the thesis's simulations;
``twin``: the stage twin, its "experiments").  Every run starts from the initial input of
``ilc_inits`` and takes ``iterations`` SQP steps (Algorithm 1).  Each run is an MLflow child run
of the stage's run, with ``rms_um`` logged per iteration (the convergence curve in the UI).
A campaign without its own ``c`` list uses ``ilc.settings.c``, so that
``python stages/ilc_campaign.py -m ilc.campaign=sim_models ilc.settings.c=0.2,0.5,0.9`` sweeps it.

Writes ``<ilc_dir>/<campaign>.npz`` (rms per trial, first and last input and output, target,
and the summary as JSON) and ``<metrics_dir>/ilc_<campaign>.json`` (the same summary) (rms before and after, reduction, status, timings).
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
    # every run its own noise stream, spawned from the process's seed in the order of the plan: the
    # same numbers however many runs go side by side
    streams = np.random.SeedSequence(pc.seed).spawn(len(plan))
    jobs = [
        ILCJob(
            inits[f"{camp.duration}/{i}/target"],
            inits[f"{camp.duration}/{i}/u0"],
            models[g],
            dataclasses.replace(ic.settings, c=c, max_iterations=camp.iterations),
            make_process(np.random.default_rng(seq)),
            camp.iterations,
        )
        for (g, i, c), seq in zip(plan, streams)
    ]
    results = run_jobs(jobs, cfg.workers)
    arrays: dict[str, np.ndarray] = {}
    runs: dict[str, Any] = {}
    with stage_run(cfg, ctx, {"campaign": name}) as log:
        for (g, init_name, c), job, res in zip(plan, jobs, results):
            label = run_label(g, init_name, c)
            arrays[f"{init_name}/target"] = job.target
            with log.child(
                label, {"gradient": g, "init": init_name, "c": c, "process": camp.process, "campaign": name}
            ) as child:
                for k, rms in enumerate(res.rms_um):
                    child.metrics({"rms_um": rms}, step=k)
                recs = res.records
                summary = {
                    "gradient": models[g].name,
                    "init": init_name,
                    "c": c,
                    "status": res.status,
                    "message": res.message,
                    "rms_um": res.rms_um,
                    "rms_before_um": res.rms_um[0],
                    "rms_after_um": res.rms_um[-1],
                    "reduction": res.reduction,
                    "trials": len(res.rms_um),
                    "wall_s": res.wall_s,
                    "jacobian_s_median": float(np.median([r.jacobian_s for r in recs])) if recs else None,
                    "qp_s_median": float(np.median([r.qp_s for r in recs])) if recs else None,
                    "qp_iterations_median": float(np.median([r.qp_iterations for r in recs])) if recs else None,
                    "step_s_median": float(np.median([r.jacobian_s + r.qp_s for r in recs])) if recs else None,
                    "qp_inaccurate": sum("inaccurate" in r.message for r in recs),
                }
                child.metrics(
                    {
                        "rms_before_um": summary["rms_before_um"],
                        "rms_after_um": summary["rms_after_um"],
                        "reduction": summary["reduction"],
                    }
                )
            runs[label] = summary
            arrays[f"{label}/rms_um"] = np.asarray(res.rms_um)
            assert res.first is not None and res.last is not None
            arrays[f"{label}/u_first"], arrays[f"{label}/y_first"] = res.first
            arrays[f"{label}/u_last"], arrays[f"{label}/y_last"] = res.last
            print(
                f"{name} {label}: rms {res.rms_um[0]:.1f} -> {res.rms_um[-1]:.1f} um in "
                f"{len(res.rms_um) - 1} iterations ({res.status}), {res.wall_s:.1f} s"
            )
        metrics = {
            "campaign": name,
            "process": camp.process,
            "duration": camp.duration,
            "samples": int(len(next(iter(arrays.values())))),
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
