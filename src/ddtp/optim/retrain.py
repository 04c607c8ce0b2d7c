"""The inputs of the next generation in the retraining cycle (Sec. 2.3-2.4): the two-stage method's
optimised inputs (and, optionally, stage 1's alone) as experiments to run on the twin, so that the
models learn where the optimiser goes (the data of generation 1, random motion and constant-speed
shapes, does not reach the inputs the optimiser asks for)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ddtp.errors import ArgumentError
from ddtp.experiments.dataset import Trajectory
from ddtp.geometry.contour import Contour, deviation_norms
from ddtp.optim.two_stage import TwoStageResult, hold


def retraining_inputs(
    cases: Sequence[tuple[str, float]],
    results: Sequence[TwoStageResult],
    contours: Mapping[str, Contour],
    include_stage1: bool,
    meta: Mapping[str, Any],
) -> tuple[list[Trajectory], list[dict[str, Any]]]:
    """The trajectories of the next generation and a summary per case.

    Each (shape, a_max) case of ``cases`` with its two-stage result gives the optimised input (and with
    ``include_stage1`` stage 1's input, with the held tail) as a :class:`Trajectory` whose metadata are
    ``source`` (``optimised_<kind>``), ``shape``, ``speed_m_s`` (NaN), ``a_max_m_s2`` and ``meta``
    (generation, seed, rate).  The summary holds the solver's (:meth:`TwoStageResult.summary`), the time
    and the deviation norms (2.11) the ANN predicts, µm.  An unconverged solve stays: its input is still
    a valid experiment (the twin checks the machine's limits)."""
    trajectories: list[Trajectory] = []
    summaries: list[dict[str, Any]] = []
    for (name, a), res in zip(cases, results):
        if res.stage2 is None:
            raise ArgumentError(
                "results", f"{name} at a_max {a:g} has no stage-2 solution (optimise it with the models)"
            )
        pred = deviation_norms(contours[name], res.stage2.gamma_m).as_um()
        summaries.append({"shape": name, "a_max_m_s2": a, "wall_s": res.wall_s, **res.summary(), "predicted_um": pred})
        kinds = [("optimised", res.r_m)] + ([("stage1", hold(res.r_stage1_m, res.settle))] if include_stage1 else [])
        for kind, r in kinds:
            info = dict(source=f"optimised_{kind}", shape=name, speed_m_s=float("nan"), a_max_m_s2=a, **meta)
            trajectories.append(Trajectory(np.asarray(r, dtype=float), info))
    return trajectories, summaries
