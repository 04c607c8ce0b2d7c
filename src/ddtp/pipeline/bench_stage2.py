"""Stage ``bench_stage2``: our Gauss-Newton SQP against IPOPT (exact and limited-memory Hessian) on the
same stage-2 instances (:func:`ddtp.optim.benchmark.run_benchmark`): each shape of
``benchmarks.stage2.shapes`` at ``benchmarks.stage2.a_max_m_s2``, (2.10) started from stage 1's input,
both axes, the ANN ``optim.results.ann``, IPOPT with up to ``benchmarks.ipopt_max_cpu_s`` of CPU.
Writes ``<reports_dir>/<benchmarks.stage2.report>.md`` (per instance and axis: each solver's gap to the
best objective, its time to within ``benchmarks.stage2.tolerance`` of it and that time over ours) and
its metrics file.  The DAG runs the short version; ``make bench-stage2`` the long one (10 min of CPU
per IPOPT solve).
"""

from __future__ import annotations

import dataclasses
from typing import Any

from ddtp.cli import StageContext
from ddtp.config.schema import Config
from ddtp.errors import DataError
from ddtp.geometry.store import load_contours
from ddtp.io import write_text
from ddtp.model.ann import load_pair
from ddtp.optim.benchmark import benchmark_metrics, benchmark_summary, benchmark_table, run_benchmark
from ddtp.reports import render
from ddtp.sysid import LTIModel
from ddtp.tracking import publish


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    bc, ipopt_s = cfg.benchmarks.stage2, cfg.benchmarks.ipopt_max_cpu_s
    oc = dataclasses.replace(cfg.optim, a_max_m_s2=bc.a_max_m_s2)
    contours = load_contours(ctx.inp(cfg.paths.geometry))
    if missing := [s for s in bc.shapes if s not in contours]:
        raise DataError(ctx.inp(cfg.paths.geometry), f"holds no contour named {missing} (benchmarks.stage2.shapes)")
    lti = LTIModel.load(ctx.inp(cfg.paths.linear_model))
    models = load_pair(ctx.inp(oc.results.ann), history=cfg.model.history, rate_hz=float(cfg.plant.input_rate_hz))
    shapes = {s: contours[s] for s in bc.shapes}
    summary = run_benchmark(shapes, lti, models, oc, cfg.plant, bc.tolerance, ipopt_s, cfg.workers)
    text = render(
        "benchmarks_stage2.md.j2",
        bench=bc,
        ann=oc.results.ann,
        profile=cfg.profile_name,
        summary=summary,
        head=benchmark_summary(summary["rows"]),
        tolerance_pct=f"{100 * bc.tolerance:g}",
        table=benchmark_table(summary["rows"], bc.tolerance),
    )
    report = ctx.out(cfg.paths.reports_dir) / f"{bc.report}.md"
    write_text(report, text)
    publish(cfg, ctx, summary, name=bc.report, artifacts={None: report}, logged=benchmark_metrics(summary["rows"]))
    print(f"bench_stage2: ours within {summary['ours_worst_gap_pct']:.2f} % of the best -> {report}")
    return summary
