"""Solvers compared on one problem: the best objective any of them reached, and the time each took
to come within a tolerance of it (a "time to target" comparison, as in performance profiles).

Each solver's run is its final objective and its objective history ``[(wall s, objective), ...]``
(one entry per iterate, the first at the start), all scored by one function.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any


@dataclass
class SolverRun:
    """One solver on one problem: its final objective, status and iterate history."""

    solver: str
    objective: float
    status: str
    iterations: int
    wall_s: float
    history: Sequence[tuple[float, float]]


def time_to(history: Sequence[tuple[float, float]], level: float) -> float | None:
    """First wall time at which the objective history is at or below ``level`` (None: never)."""
    for t, f in history:
        if f <= level:
            return float(t)
    return None


def compare(runs: Sequence[SolverRun], reference: str, tolerance: float = 0.01) -> list[dict[str, Any]]:
    """One row per run: the best objective of all runs, the run's gap to it, its time to within
    ``tolerance`` (relative) of it, and that time over the ``reference`` solver's.

    The level is best * (1 + tolerance) for a positive best objective.  A run whose history never
    reaches the level has no time; the ratio is then None.
    """
    best = min(r.objective for r in runs)
    level = best * (1.0 + tolerance) if best > 0 else best + tolerance * abs(best)
    times: Mapping[str, float | None] = {r.solver: time_to([*r.history, (r.wall_s, r.objective)], level) for r in runs}
    ref = times.get(reference)
    rows = []
    for r in runs:
        t = times[r.solver]
        rows.append(
            {
                "solver": r.solver,
                "objective": r.objective,
                "gap_pct": 100.0 * (r.objective - best) / abs(best),
                "best_objective": best,
                "status": r.status,
                "iterations": r.iterations,
                "wall_s": r.wall_s,
                "time_to_best_s": t,
                "time_vs_reference": (t / ref) if (t is not None and ref is not None and ref > 0) else None,
            }
        )
    return rows
