"""Stage 2 (2.10) by three solvers on the same instances: our Gauss-Newton SQP against IPOPT with the
exact Hessian and with its limited-memory (L-BFGS) Hessian.

:func:`solve_with` runs one of :data:`SOLVERS` on one axis problem (a worker's piece); every iterate of
every solver is scored by one function (the SQP's exact-penalty merit of the torch network), and
:func:`benchmark_rows` compares the solvers of each instance and axis with :func:`ddtp.optim.compare.compare`
(the best objective any reached, each one's gap to it, its time to come within a tolerance of it and
that time over ours); :func:`benchmark_summary` gives the headline numbers and :func:`run_benchmark`
does all of it, from the contours to the record the report and its metrics file are written from.
"""

from __future__ import annotations

import platform
from collections.abc import Mapping, Sequence
from typing import Any

from ddtp.config.schema import OptimConfig, PlantConfig
from ddtp.geometry.contour import Contour
from ddtp.model.ann import AxisANN
from ddtp.optim.compare import SolverRun, compare
from ddtp.optim.settings import Stage2Settings
from ddtp.optim.stage1 import solve_stage1
from ddtp.optim.stage2 import AxisProblem, AxisSolution, axis_problems, solve_axis
from ddtp.optim.stage2_ipopt import solve_axis_ipopt
from ddtp.optim.two_stage import stage1_problem, stage2_from_stage1
from ddtp.parallel import call, cores, process_map, worker_count
from ddtp.sysid import LTIModel

OURS = "ours (GN-SQP + OSQP)"
SOLVERS = (OURS, "IPOPT exact Hessian", "IPOPT limited-memory")


def solve_with(label: str, ap: AxisProblem, settings: Stage2Settings, ipopt_max_cpu_s: float) -> AxisSolution:
    """One solver of :data:`SOLVERS` on one axis problem: ours with ``settings``, IPOPT with up to
    ``ipopt_max_cpu_s`` of CPU (:func:`ddtp.optim.stage2_ipopt.solve_axis_ipopt`: lifted formulation,
    structured derivatives)."""
    if label == OURS:
        return solve_axis(ap, settings)
    hessian = "exact" if "exact" in label else "limited-memory"
    return solve_axis_ipopt(ap, hessian=hessian, max_cpu_time_s=ipopt_max_cpu_s)


def stage2_instances(
    contours: Mapping[str, Contour],
    lti: LTIModel,
    models: tuple[AxisANN, AxisANN],
    cfg: OptimConfig,
    plant: PlantConfig,
) -> tuple[dict[str, dict[str, Any]], dict[tuple[str, str], AxisProblem]]:
    """The benchmark's instances: for each contour stage 1 (2.8) with the linear model, then (2.10)
    started from it (:func:`ddtp.optim.two_stage.stage2_from_stage1`: Xi_bar at the input rate, stage
    1's input, the held tail), split into its two axis problems.  Returns per shape what the instance
    is (samples M, tail, stage 1's T and status) and the axis problems by (shape, axis)."""
    instances: dict[str, dict[str, Any]] = {}
    problems: dict[tuple[str, str], AxisProblem] = {}
    for shape, contour in contours.items():
        res1 = solve_stage1(stage1_problem(contour, lti, cfg, plant))
        p2 = stage2_from_stage1(contour, res1, models, cfg, plant)
        instances[shape] = {
            "M": len(p2.target_m),
            "tail": p2.tail,
            "stage1_T_s": res1.duration_s,
            "stage1_status": res1.status,
        }
        problems.update({(shape, axis): ap for axis, ap in zip("xy", axis_problems(p2, cfg.stage2))})
    return instances, problems


def solve_all(
    problems: Mapping[tuple[str, str], AxisProblem], settings: Stage2Settings, ipopt_max_cpu_s: float, workers: int = 0
) -> dict[tuple[str, str], dict[str, AxisSolution]]:
    """Every solver of :data:`SOLVERS` on every axis problem, each solve in a worker of its own (one core
    each, :func:`ddtp.parallel.process_map`; ``workers`` 0: one per core), the solvers of one instance
    side by side; (shape, axis) -> solver -> solution."""
    jobs = [(key, label, ap) for key, ap in problems.items() for label in SOLVERS]
    sols = process_map(call, [(solve_with, (label, ap, settings, ipopt_max_cpu_s)) for _, label, ap in jobs], workers)
    out: dict[tuple[str, str], dict[str, AxisSolution]] = {}
    for (key, label, _), sol in zip(jobs, sols):
        out.setdefault(key, {})[label] = sol
    return out


def benchmark_rows(
    solutions: Mapping[tuple[str, str], Mapping[str, AxisSolution]], tolerance: float
) -> list[dict[str, Any]]:
    """Per (shape, axis) instance, in order, one row per solver (:func:`ddtp.optim.compare.compare`
    against ours, ``tolerance`` relative), with the instance's keys and the SQP's criticality measure
    (µm², None for IPOPT) beside it."""
    rows: list[dict[str, Any]] = []
    for (shape, axis), mine in solutions.items():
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
        for row in compare(runs, reference=OURS, tolerance=tolerance):
            chi = mine[row["solver"]].stats.get("criticality_um2")
            rows.append({"shape": shape, "axis": axis, **row, "criticality_um2": chi})
    return rows


def benchmark_summary(rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The headline numbers: our worst gap to the best objective (percent), the least of IPOPT's times
    to within the tolerance over ours (None where IPOPT never gets there), and how many of IPOPT's runs
    never do, of how many."""
    ours = [r for r in rows if r["solver"] == OURS]
    theirs = [r for r in rows if r["solver"] != OURS]
    speedups = [r["time_vs_reference"] for r in theirs if r["time_vs_reference"] is not None]
    return {
        "ours_worst_gap_pct": max(r["gap_pct"] for r in ours),
        "min_speedup": min(speedups) if speedups else None,
        "ipopt_not_reached": sum(r["time_to_best_s"] is None for r in theirs),
        "ipopt_runs": len(theirs),
    }


def run_benchmark(
    contours: Mapping[str, Contour],
    lti: LTIModel,
    models: tuple[AxisANN, AxisANN],
    cfg: OptimConfig,
    plant: PlantConfig,
    tolerance: float,
    ipopt_max_cpu_s: float,
    workers: int = 0,
) -> dict[str, Any]:
    """The benchmark on ``contours``' instances (:func:`stage2_instances`), every solver once on each
    (:func:`solve_all`), compared within ``tolerance`` (relative, :func:`benchmark_rows`): the
    instances, the rows, IPOPT's CPU budget (s), the headline numbers of :func:`benchmark_summary`
    (but the count of IPOPT's runs), this CPU and the torch threads each solve had."""
    instances, problems = stage2_instances(contours, lti, models, cfg, plant)
    solutions = solve_all(problems, cfg.stage2, ipopt_max_cpu_s, workers)
    rows = benchmark_rows(solutions, tolerance)
    head = benchmark_summary(rows)
    return {
        "instances": instances,
        "rows": rows,
        "ipopt_max_cpu_s": ipopt_max_cpu_s,
        "ours_worst_gap_pct": head["ours_worst_gap_pct"],
        "min_speedup": head["min_speedup"],
        "ipopt_not_reached": head["ipopt_not_reached"],
        "cpu": platform.processor() or platform.machine(),
        "torch_threads": max(1, cores() // worker_count(len(problems) * len(SOLVERS), workers)),
    }


def benchmark_table(rows: Sequence[Mapping[str, Any]], tolerance: float) -> list[dict[str, Any]]:
    """The report's table: the rows of :func:`benchmark_rows` under their headers (objectives µm², times
    s; the time to within ``tolerance`` of the best, relative, named with it in percent)."""
    return [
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
            f"time to within {100 * tolerance:g} % of best, s": r["time_to_best_s"],
            "vs ours": r["time_vs_reference"],
        }
        for r in rows
    ]


def metric_name(row: Mapping[str, Any]) -> str:
    """A row's key among the logged metrics: ``<shape>_<axis>_<ours|ipopt_exact|ipopt_lbfgs>``."""
    solver = "ours" if row["solver"] == OURS else "ipopt_exact" if "exact" in row["solver"] else "ipopt_lbfgs"
    return f"{row['shape']}_{row['axis']}_{solver}"


def benchmark_metrics(rows: Sequence[Mapping[str, Any]]) -> dict[str, float]:
    """The run's metrics: our worst gap (percent), the least speed-up where IPOPT reached the tolerance,
    and each row's objective (µm²) and wall time (s) under :func:`metric_name`."""
    head = benchmark_summary(rows)
    out = {"ours_worst_gap_pct": head["ours_worst_gap_pct"]}
    if head["min_speedup"] is not None:
        out["min_speedup"] = head["min_speedup"]
    for r in rows:
        out.update({f"{metric_name(r)}_objective_um2": r["objective"], f"{metric_name(r)}_wall_s": r["wall_s"]})
    return out
