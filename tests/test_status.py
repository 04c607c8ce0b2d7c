"""ddtp.status: one outcome enum for every solver, the solver's own words beside it."""

from __future__ import annotations

import json

from ddtp.status import SolverStatus, from_ipopt


def test_ipopt_statuses_map_onto_the_enum_and_only_optimal_ones_count_as_success():
    assert from_ipopt("Solve_Succeeded") is SolverStatus.CONVERGED
    assert from_ipopt("Solved_To_Acceptable_Level").ok
    assert from_ipopt("Maximum_Iterations_Exceeded") is SolverStatus.MAX_ITERATIONS
    assert from_ipopt("Maximum_CpuTime_Exceeded") is SolverStatus.TIME_LIMIT
    assert from_ipopt("Infeasible_Problem_Detected") is SolverStatus.INFEASIBLE
    assert from_ipopt("Restoration_Failed") is SolverStatus.STALLED
    assert from_ipopt("Invalid_Number_Detected") is SolverStatus.FAILED  # anything unlisted
    assert [s for s in SolverStatus if s.ok] == [SolverStatus.CONVERGED]


def test_a_status_reads_and_serialises_as_its_value():
    assert SolverStatus.MAX_ITERATIONS == "max_iterations" and f"{SolverStatus.QP_FAILED}" == "qp_failed"
    assert json.loads(json.dumps({"status": SolverStatus.CONVERGED})) == {"status": "converged"}
