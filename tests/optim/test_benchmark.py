"""ddtp.optim.benchmark: the solvers of each stage-2 instance compared, and the headline numbers."""

from __future__ import annotations

import pytest

from conftest import toy_problem
from ddtp.optim.benchmark import (
    OURS,
    SOLVERS,
    benchmark_rows,
    benchmark_summary,
    benchmark_table,
    metric_name,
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


def test_rows_compare_the_solvers_of_each_instance_against_ours():
    exact, lbfgs = SOLVERS[1:]
    solutions = {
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
    rows = benchmark_rows(solutions, tolerance=0.01)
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
