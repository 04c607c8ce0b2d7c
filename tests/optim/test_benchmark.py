"""ddtp.optim.benchmark: the solvers of each stage-2 instance compared, and the headline numbers."""

from __future__ import annotations

import pytest

from conftest import toy_problem
from ddtp import parallel
from ddtp.optim import benchmark
from ddtp.optim.benchmark import (
    OURS,
    SOLVERS,
    benchmark_metrics,
    benchmark_rows,
    benchmark_summary,
    benchmark_table,
    metric_name,
    run_benchmark,
    solve_with,
)
from ddtp.optim.settings import Stage2Settings
from ddtp.optim.stage2 import AxisSolution, solve_axis
from ddtp.status import SolverStatus


def solution(objective, history, wall_s, chi=None):
    stats = {"iterations": len(history), "solve_s": wall_s, "history": history}
    if chi is not None:
        stats["criticality_um2"] = chi
    return AxisSolution(None, None, objective, SolverStatus.CONVERGED, stats=stats)


def solutions_two_instances():
    exact, lbfgs = SOLVERS[1:]
    return {
        ("r", "x"): {
            OURS: solution(100.5, [(0.0, 200.0), (0.5, 101.0)], 1.0, chi=0.1),
            exact: solution(100.0, [(0.0, 200.0), (2.0, 100.9)], 3.0),
            lbfgs: solution(150.0, [(0.0, 200.0)], 3.0),
        },
        ("r", "y"): {
            OURS: solution(10.0, [(0.0, 20.0)], 1.0, chi=0.0),
            exact: solution(10.0, [(0.0, 20.0), (4.0, 10.0)], 4.0),
        },
    }


def test_rows_compare_the_solvers_of_each_instance_against_ours():
    exact, lbfgs = SOLVERS[1:]
    rows = benchmark_rows(solutions_two_instances(), tolerance=0.01)
    assert [(r["shape"], r["axis"], r["solver"]) for r in rows] == [
        ("r", "x", OURS),
        ("r", "x", exact),
        ("r", "x", lbfgs),
        ("r", "y", OURS),
        ("r", "y", exact),
    ]
    assert rows[0]["criticality_um2"] == 0.1 and rows[1]["criticality_um2"] is None
    assert rows[1]["time_vs_reference"] == pytest.approx(4.0)  # 2.0 s against our 0.5 s
    head = benchmark_summary(rows)
    assert head["ours_worst_gap_pct"] == pytest.approx(0.5)
    # IPOPT exact reaches the y instance's best at 4 s, we at 1 s (our final objective): 4x
    assert head["min_speedup"] == pytest.approx(4.0)
    assert head["ipopt_not_reached"] == 1 and head["ipopt_runs"] == 3
    table = benchmark_table(rows, 0.01)
    assert list(table[0])[9] == "time to within 1 % of best, s" and table[1]["vs ours"] == rows[1]["time_vs_reference"]
    assert [metric_name(r) for r in rows[:3]] == ["r_x_ours", "r_x_ipopt_exact", "r_x_ipopt_lbfgs"]


def test_ours_is_the_pipelines_solver():
    ap, settings = toy_problem(), Stage2Settings()
    mine, direct = solve_with(OURS, ap, settings, 1.0), solve_axis(ap, settings)
    assert mine.objective == pytest.approx(direct.objective, rel=1e-9)


def test_run_benchmark_records_the_instances_rows_and_headline(monkeypatch):
    """The record the report and its metrics file are written from: the keys in their order, the
    headline numbers of the rows, and one torch thread per solve when the solves fill the cores."""
    seen = {}

    def instances(contours, lti, models, cfg, plant):
        seen["instances"] = (list(contours), lti, models, cfg, plant)
        return {"r": {"M": 40}}, {("r", "x"): "px", ("r", "y"): "py"}

    def solve_all(problems, settings, ipopt_max_cpu_s, workers):
        seen["solve"] = (list(problems), settings, ipopt_max_cpu_s, workers)
        return solutions_two_instances()

    monkeypatch.setattr(benchmark, "stage2_instances", instances)
    monkeypatch.setattr(benchmark, "solve_all", solve_all)
    for module in (benchmark, parallel):
        monkeypatch.setattr(module, "cores", lambda: 4)
    cfg = type("Optim", (), {"stage2": "s2"})()
    out = run_benchmark({"r": "contour"}, "lti", "models", cfg, "plant", 0.01, 30.0, workers=0)
    assert seen == {
        "instances": (["r"], "lti", "models", cfg, "plant"),
        "solve": ([("r", "x"), ("r", "y")], "s2", 30.0, 0),
    }
    assert list(out) == [
        "instances",
        "rows",
        "ipopt_max_cpu_s",
        "ours_worst_gap_pct",
        "min_speedup",
        "ipopt_not_reached",
        "cpu",
        "torch_threads",
    ]
    assert out["instances"] == {"r": {"M": 40}} and len(out["rows"]) == 5 and out["ipopt_max_cpu_s"] == 30.0
    assert out["ours_worst_gap_pct"] == pytest.approx(0.5) and out["min_speedup"] == pytest.approx(4.0)
    assert out["ipopt_not_reached"] == 1 and out["torch_threads"] == 1  # 6 solves on 4 cores: one each
    for module in (benchmark, parallel):
        monkeypatch.setattr(module, "cores", lambda: 12)
    assert run_benchmark({"r": "c"}, "lti", "models", cfg, "plant", 0.01, 30.0)["torch_threads"] == 2  # 12 // 6


def test_metrics_are_the_headline_and_each_row_by_its_name():
    rows = benchmark_rows(solutions_two_instances(), tolerance=0.01)
    logged = benchmark_metrics(rows)
    assert logged["ours_worst_gap_pct"] == pytest.approx(0.5) and logged["min_speedup"] == pytest.approx(4.0)
    assert logged["r_x_ipopt_lbfgs_objective_um2"] == 150.0 and logged["r_y_ours_wall_s"] == 1.0
    assert len(logged) == 2 + 2 * len(rows)
    never = [r for r in rows if r["solver"] == OURS]  # no IPOPT run: no speed-up to log
    assert "min_speedup" not in benchmark_metrics(never)
