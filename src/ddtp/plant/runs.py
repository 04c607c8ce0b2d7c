"""An input set run on the stage twin: every trajectory's logged output, the set split into training
and validation trajectories, and the wall time it took (the ``experiments`` stage's simulation)."""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass

import numpy as np

from ddtp.config.schema import PlantConfig
from ddtp.experiments.dataset import TrajectorySet
from ddtp.plant.twin import StageTwin


@dataclass
class TwinRun:
    """What :func:`run_on_twin` returns.

    Attributes
    ----------
    logs
        The inputs with their outputs gamma, each marked ``train`` or ``validation``.
    wall_s
        Wall time of the simulation and the split, seconds.
    warnings
        The messages of the warnings the twin raised, in order.
    """

    logs: TrajectorySet
    wall_s: float
    warnings: list[str]


def run_on_twin(
    inputs: TrajectorySet,
    plant: PlantConfig,
    seed: int,
    batch_size: int,
    validation_fraction: float,
    progress: bool = False,
) -> TwinRun:
    """Outputs of every input of ``inputs`` on the twin of ``plant`` (its noise seeded by ``seed``,
    ``batch_size`` trajectories at once), then the seeded split by trajectory
    (:meth:`TrajectorySet.assign_split` with ``validation_fraction`` and ``seed``).  The twin's guard
    raises :class:`~ddtp.errors.PlantLimitError` for an input it refuses, naming it by its index and shape."""
    twin = StageTwin(plant)
    names = [f"trajectory {k} ({t.meta['shape']})" for k, t in enumerate(inputs)]
    t0 = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        outputs = twin.run(
            [t.r for t in inputs],
            np.random.default_rng(seed),
            batch_size=batch_size,
            progress=progress,
            names=names,
        )
    logs = inputs.with_outputs(outputs).assign_split(validation_fraction, seed)
    return TwinRun(logs, time.perf_counter() - t0, [str(w.message) for w in caught])
