"""ddtp.plotting.chapter2: what a figure draws from the files the stages wrote."""

from __future__ import annotations

import numpy as np

from ddtp.experiments.dataset import Trajectory
from ddtp.plotting.chapter2 import training_sample


def traj(source: str, shape: str) -> Trajectory:
    return Trajectory(np.zeros((3, 2)), {"source": source, "shape": shape})


def test_the_training_sample_is_random_motion_and_one_spiral():
    logs = [traj("random", "random")] * 5 + [traj("regular", "circle_1"), traj("regular", "spiral_2")]
    picked = training_sample(logs, 4)
    assert [t.meta["shape"] for t in picked] == ["random", "random", "random", "spiral_2"]
    # without a spiral: another regular shape; with few random trajectories: fewer than asked
    assert [t.meta["shape"] for t in training_sample(logs[:1] + logs[5:6], 4)] == ["random", "circle_1"]
    assert len(training_sample(logs, 1)) == 1 and training_sample(logs, 1)[0].meta["shape"] == "spiral_2"
