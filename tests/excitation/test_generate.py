"""ddtp.excitation.generate: the summary of an input set."""

from __future__ import annotations

import numpy as np

from ddtp.excitation.generate import excitation_summary
from ddtp.experiments.dataset import Trajectory, TrajectorySet


def test_summary_counts_and_durations_per_source():
    inputs = TrajectorySet(
        [
            Trajectory(np.zeros((400, 2)), {"source": "random", "shape": "random"}),
            Trajectory(np.zeros((200, 2)), {"source": "random", "shape": "random"}),
            Trajectory(np.zeros((100, 2)), {"source": "regular", "shape": "circle_1"}),
        ]
    )
    s = excitation_summary(inputs, rate_hz=400.0)
    assert (s["trajectories"], s["random"], s["regular"]) == (3, 2, 1)
    assert s["duration_s"] == 700 / 400 and s["random_duration_s"] == 600 / 400
