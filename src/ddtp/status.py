"""How a solve ended: one enum for every solver of the library, the solver's own words beside it.

Every result (``Stage1Result``, ``AxisSolution``/``Stage2Result``, the OB-ILC's ``IterationRecord``
and ``TrialRun``) carries ``status``, a :class:`SolverStatus`, and ``message``, what the solver
itself reported (IPOPT's return status, OSQP's status, the SQP's reason).  ``SolverStatus`` is a
``StrEnum``: it prints, compares and serialises as its value (``"converged"``).
"""

from __future__ import annotations

from enum import StrEnum


class SolverStatus(StrEnum):
    CONVERGED = "converged"  # optimal to the solver's tolerance (or, for IPOPT, its acceptable level)
    MAX_ITERATIONS = "max_iterations"
    TIME_LIMIT = "time_limit"
    STALLED = "stalled"  # no progress possible (a trust region below its minimum, a restoration failure)
    INFEASIBLE = "infeasible"
    QP_FAILED = "qp_failed"  # a subproblem did not solve; the iterate before it is returned
    FAILED = "failed"  # anything else (an error the solver raised, a numerical failure)

    @property
    def ok(self) -> bool:
        return self is SolverStatus.CONVERGED


_IPOPT = {
    "Solve_Succeeded": SolverStatus.CONVERGED,
    "Solved_To_Acceptable_Level": SolverStatus.CONVERGED,
    "Maximum_Iterations_Exceeded": SolverStatus.MAX_ITERATIONS,
    "Maximum_CpuTime_Exceeded": SolverStatus.TIME_LIMIT,
    "Maximum_WallTime_Exceeded": SolverStatus.TIME_LIMIT,
    "Infeasible_Problem_Detected": SolverStatus.INFEASIBLE,
    "Restoration_Failed": SolverStatus.STALLED,
    "Search_Direction_Becomes_Too_Small": SolverStatus.STALLED,
}


def from_ipopt(return_status: str) -> SolverStatus:
    """The status of IPOPT's ``return_status`` (CasADi's ``stats()``)."""
    return _IPOPT.get(return_status, SolverStatus.FAILED)
