"""Stage ``bench_stage2``: our Gauss-Newton SQP against IPOPT on the same stage-2 instances
(:mod:`ddtp.optim.benchmark`).

Instances: each shape of ``benchmarks.stage2.shapes`` at ``benchmarks.stage2.a_max_m_s2``: stage 1
with the linear model, the surrogate target (2.9) at the input rate, stage 1's input as the
start (:func:`ddtp.optim.two_stage.stage2_from_stage1`), both axes, the held tail included, the ANN
``optim.results.ann``.  Solvers, one run each: ours with the pipeline's settings (it stops on its
first-order criticality measure, or reports that it stalled), IPOPT with the exact Hessian and with
its limited-memory Hessian, each with up to ``benchmarks.ipopt_max_cpu_s`` of CPU.  Per instance and
axis the table gives the best objective any solver reached, each solver's gap to it and its time to
come within ``benchmarks.stage2.tolerance`` of it, and that time over ours.  The DAG runs the short
version (the default profile's CPU budget); ``make bench-stage2`` runs the long one (10 min of CPU per
IPOPT solve) into ``reports/benchmarks_stage2_long.md``.
"""

from __future__ import annotations

import dataclasses
import platform
from typing import Any

from ddtp.cli import StageContext
from ddtp.config.schema import Config
from ddtp.errors import DataError
from ddtp.geometry.store import load_contours
from ddtp.io import write_json, write_text
from ddtp.model.ann import load_pair
from ddtp.optim.benchmark import (
    SOLVERS,
    benchmark_rows,
    benchmark_summary,
    benchmark_table,
    metric_name,
    solve_all,
    stage2_instances,
)
from ddtp.parallel import cores, worker_count
from ddtp.reports import render
from ddtp.sysid import LTIModel
from ddtp.tracking import stage_run


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    bc = cfg.benchmarks.stage2
    oc = dataclasses.replace(cfg.optim, a_max_m_s2=bc.a_max_m_s2)
    contours = load_contours(ctx.inp(cfg.paths.geometry))
    missing = [s for s in bc.shapes if s not in contours]
    if missing:
        raise DataError(ctx.inp(cfg.paths.geometry), f"holds no contour named {missing} (benchmarks.stage2.shapes)")
    lti = LTIModel.load(ctx.inp(cfg.paths.linear_model))
    models = load_pair(ctx.inp(oc.results.ann), history=cfg.model.history, rate_hz=float(cfg.plant.input_rate_hz))
    instances, problems = stage2_instances({s: contours[s] for s in bc.shapes}, lti, models, oc, cfg.plant)
    solutions = solve_all(problems, oc.stage2, cfg.benchmarks.ipopt_max_cpu_s, cfg.workers)
    rows = benchmark_rows(solutions, bc.tolerance)
    for shape, axis in solutions:
        mine = [r for r in rows if (r["shape"], r["axis"]) == (shape, axis)]
        line = "; ".join(f"{r['solver']} {r['objective']:.0f} ({r['status']})" for r in mine)
        print(f"bench_stage2 {shape} {axis}: {line}", flush=True)
    head = benchmark_summary(rows)
    summary = {
        "instances": instances,
        "rows": rows,
        "ipopt_max_cpu_s": cfg.benchmarks.ipopt_max_cpu_s,
        "ours_worst_gap_pct": head["ours_worst_gap_pct"],
        "min_speedup": head["min_speedup"],
        "ipopt_not_reached": head["ipopt_not_reached"],
        "cpu": platform.processor() or platform.machine(),
        "torch_threads": max(1, cores() // worker_count(len(problems) * len(SOLVERS), cfg.workers)),
    }
    text = render(
        "benchmarks_stage2.md.j2",
        bench=bc,
        ann=oc.results.ann,
        profile=cfg.profile_name,
        summary=summary,
        head=head,
        tolerance_pct=f"{100 * bc.tolerance:g}",
        table=benchmark_table(rows, bc.tolerance),
    )
    report = ctx.out(cfg.paths.reports_dir) / f"{bc.report}.md"
    write_text(report, text)
    write_json(ctx.out(cfg.paths.metrics_dir) / f"{bc.report}.json", summary)
    with stage_run(cfg, ctx) as log:
        log.metrics(
            {
                "ours_worst_gap_pct": head["ours_worst_gap_pct"],
                **({"min_speedup": head["min_speedup"]} if head["min_speedup"] is not None else {}),
            }
        )
        for r in rows:
            log.metrics({f"{metric_name(r)}_objective_um2": r["objective"], f"{metric_name(r)}_wall_s": r["wall_s"]})
        log.artifact(report)
    print(text.removesuffix("\n"))
    return summary
