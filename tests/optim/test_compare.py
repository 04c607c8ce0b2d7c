"""ddtp.optim.compare: best objective of all solvers, each solver's time to within a tolerance of it."""

from __future__ import annotations

import pytest

from ddtp.optim.compare import SolverRun, compare, time_to


def test_time_to_a_level_is_the_first_iterate_at_or_below_it():
    h = [(0.0, 10.0), (1.0, 5.0), (2.0, 3.0), (3.0, 2.9)]
    assert time_to(h, 5.0) == 1.0 and time_to(h, 2.95) == 3.0 and time_to(h, 1.0) is None


def test_rows_give_the_gap_the_time_to_best_and_the_ratio_to_the_reference():
    ours = SolverRun("ours", 100.5, "converged", 10, 2.0, [(0.0, 200.0), (0.5, 101.0), (2.0, 100.5)])
    lbfgs = SolverRun("lbfgs", 100.0, "cpu", 300, 60.0, [(0.0, 200.0), (10.0, 102.0), (40.0, 100.9), (60.0, 100.0)])
    slow = SolverRun("exact", 150.0, "cpu", 300, 60.0, [(0.0, 200.0), (60.0, 150.0)])
    rows = {r["solver"]: r for r in compare([ours, lbfgs, slow], reference="ours", tolerance=0.01)}
    assert all(r["best_objective"] == 100.0 for r in rows.values())
    assert rows["ours"]["gap_pct"] == pytest.approx(0.5) and rows["exact"]["gap_pct"] == pytest.approx(50.0)
    # within 1 % of 100: level 101
    assert rows["ours"]["time_to_best_s"] == 0.5 and rows["lbfgs"]["time_to_best_s"] == 40.0
    assert rows["lbfgs"]["time_vs_reference"] == pytest.approx(80.0)
    assert rows["exact"]["time_to_best_s"] is None and rows["exact"]["time_vs_reference"] is None
