"""Stage ``bench_stage2``: our Gauss-Newton SQP against IPOPT on the same stage-2 instances.

Instances: each shape of ``benchmarks.stage2.shapes`` at ``benchmarks.stage2.a_max_m_s2``: stage 1
with the linear model, the surrogate target (2.9) at the input rate, stage 1's input as the
start, both axes, the held tail included, the ANN ``optim.results.ann``.  Solvers, one run each:

- ours (:func:`ddtp.optim.stage2.solve_axis`), the pipeline's settings; it stops on its
  first-order criticality measure (or reports that it stalled);
- IPOPT with the exact Hessian and IPOPT with its limited-memory (L-BFGS) Hessian
  (:func:`ddtp.optim.stage2_ipopt.solve_axis_ipopt`: lifted formulation, structured derivatives),
  each with up to ``benchmarks.ipopt_max_cpu_s`` of CPU.

Every iterate of every solver is scored by one function (the SQP's exact-penalty merit of the
torch network; :func:`ddtp.optim.compare.compare`): per instance and axis the table gives the best
objective any solver reached, each solver's gap to it and its time to come within
``benchmarks.stage2.tolerance`` of it, and that time over ours.  The DAG runs the short version
(the default profile's CPU budget); ``make bench-stage2`` runs the long one (10 min of CPU per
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
from ddtp.optim.compare import SolverRun, compare
from ddtp.optim.stage1 import solve_stage1, surrogate_target
from ddtp.optim.stage2 import axis_problems, solve_axis
from ddtp.optim.stage2_ipopt import solve_axis_ipopt
from ddtp.optim.two_stage import stage1_input, stage1_problem, stage2_problem
from ddtp.parallel import call, cores, process_map, worker_count
from ddtp.reports import markdown_table
from ddtp.sysid import LTIModel
from ddtp.tracking import stage_run

OURS = "ours (GN-SQP + OSQP)"
SOLVERS = (OURS, "IPOPT exact Hessian", "IPOPT limited-memory")


def solve_with(label: str, ap: Any, settings: Any, ipopt_max_cpu_s: float) -> Any:
    """One solver of :data:`SOLVERS` on one axis problem (a worker's piece)."""
    if label == OURS:
        return solve_axis(ap, settings)
    hessian = "exact" if "exact" in label else "limited-memory"
    return solve_axis_ipopt(ap, hessian=hessian, max_cpu_time_s=ipopt_max_cpu_s)


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    bc = cfg.benchmarks.stage2
    oc = dataclasses.replace(cfg.optim, a_max_m_s2=bc.a_max_m_s2)
    contours = load_contours(ctx.inp(cfg.paths.geometry))
    missing = [s for s in bc.shapes if s not in contours]
    if missing:
        raise DataError(ctx.inp(cfg.paths.geometry), f"holds no contour named {missing} (benchmarks.stage2.shapes)")
    lti = LTIModel.load(ctx.inp(cfg.paths.linear_model))
    folder = ctx.inp(oc.results.ann)
    models = load_pair(folder, history=cfg.model.history, rate_hz=float(cfg.plant.input_rate_hz))
    rate = float(cfg.plant.input_rate_hz)
    settings = oc.stage2
    rows: list[dict[str, Any]] = []
    instances: dict[str, Any] = {}
    jobs: list[tuple[tuple[str, str], str, Any]] = []
    for shape in bc.shapes:
        res1 = solve_stage1(stage1_problem(contours[shape], lti, oc, cfg.plant))
        xi_bar = surrogate_target(contours[shape], res1, rate)
        p2 = stage2_problem(xi_bar, stage1_input(res1, len(xi_bar), oc, cfg.plant), models, oc, cfg.plant)
        instances[shape] = {
            "M": len(xi_bar),
            "tail": p2.tail,
            "stage1_T_s": res1.duration_s,
            "stage1_status": res1.status,
        }
        for axis, ap in zip("xy", axis_problems(p2, settings)):
            jobs += [((shape, axis), label, ap) for label in SOLVERS]
    # every solve in a worker of its own (one core each; ddtp.parallel), the solvers of one instance side by side
    sols = process_map(
        call,
        [(solve_with, (label, ap, settings, cfg.benchmarks.ipopt_max_cpu_s)) for _, label, ap in jobs],
        cfg.workers,
    )
    for shape, axis in dict.fromkeys(key for key, _, _ in jobs):
        mine = {label: sol for (key, label, _), sol in zip(jobs, sols) if key == (shape, axis)}
        runs = [
            SolverRun(
                name,
                s.objective,
                s.status,
                int(s.stats.get("iterations", -1)),
                s.stats["solve_s"],
                s.stats.get("history", []),
            )
            for name, s in mine.items()
        ]
        for row in compare(runs, reference=OURS, tolerance=bc.tolerance):
            chi = mine[row["solver"]].stats.get("criticality_um2")
            rows.append({"shape": shape, "axis": axis, **row, "criticality_um2": chi})
        print(
            f"bench_stage2 {shape} {axis}: "
            + "; ".join(f"{r['solver']} {r['objective']:.0f} ({r['status']})" for r in rows[-3:]),
            flush=True,
        )
    table = [
        {
            "shape": r["shape"],
            "axis": r["axis"],
            "solver": r["solver"],
            "best objective µm²": r["best_objective"],
            "objective µm²": r["objective"],
            "gap %": r["gap_pct"],
            "status": r["status"],
            "iterations": r["iterations"],
            "wall s": r["wall_s"],
            f"time to within {100 * bc.tolerance:g} % of best, s": r["time_to_best_s"],
            "vs ours": r["time_vs_reference"],
        }
        for r in rows
    ]
    ours = [r for r in rows if r["solver"] == OURS]
    theirs = [r for r in rows if r["solver"] != OURS]
    worst_gap = max(r["gap_pct"] for r in ours)
    speedups = [r["time_vs_reference"] for r in theirs if r["time_vs_reference"] is not None]
    not_reached = sum(r["time_to_best_s"] is None for r in theirs)
    summary = {
        "instances": instances,
        "rows": rows,
        "ipopt_max_cpu_s": cfg.benchmarks.ipopt_max_cpu_s,
        "ours_worst_gap_pct": worst_gap,
        "min_speedup": min(speedups) if speedups else None,
        "ipopt_not_reached": not_reached,
        "cpu": platform.processor() or platform.machine(),
        "torch_threads": max(1, cores() // worker_count(len(jobs), cfg.workers)),
    }
    text = "\n".join(
        [
            f"# Stage 2 (2.10): our Gauss-Newton SQP against IPOPT ({bc.report})",
            "",
            f"Shapes {', '.join(bc.shapes)} at a_max = {bc.a_max_m_s2:g} m/s², both axes, ANN `{oc.results.ann}`; same start "
            f"(stage 1's input), same instance, every iterate scored by one function (the exact-penalty merit of the torch "
            f"network); IPOPT stopped after {cfg.benchmarks.ipopt_max_cpu_s:g} s of CPU per solve; {summary['torch_threads']} "
            f"torch thread(s) per solve, each solve in a process of its own, {summary['cpu']}.  Generated by `python stages/bench_stage2.py` (profile `{cfg.profile_name}`).",
            "",
            f"Ours ends within {worst_gap:.2f} % of the best objective any solver reached, on every instance and axis; "
            + (
                f"IPOPT needs at least {min(speedups):.1f}x our time to come within {100 * bc.tolerance:g} % of it"
                if speedups
                else "IPOPT never comes within the tolerance"
            )
            + (f" ({not_reached} of {len(theirs)} IPOPT runs never do)." if not_reached else "."),
            "",
            markdown_table(table, list(table[0].keys()), digits=2),
        ]
    )
    name = bc.report
    write_text(ctx.out(cfg.paths.reports_dir) / f"{name}.md", text + "\n")
    write_json(ctx.out(cfg.paths.metrics_dir) / f"{name}.json", summary)
    with stage_run(cfg, ctx) as log:
        log.metrics({"ours_worst_gap_pct": worst_gap, **({"min_speedup": min(speedups)} if speedups else {})})
        for r in rows:
            key = f"{r['shape']}_{r['axis']}_{'ours' if r['solver'] == OURS else 'ipopt_exact' if 'exact' in r['solver'] else 'ipopt_lbfgs'}"
            log.metrics({f"{key}_objective_um2": r["objective"], f"{key}_wall_s": r["wall_s"]})
        log.artifact(ctx.out(cfg.paths.reports_dir) / f"{name}.md")
    print(text)
    return summary
