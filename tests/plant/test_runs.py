"""ddtp.plant.runs: an input set on the twin, its outputs and its seeded split."""

from __future__ import annotations

import numpy as np

from conftest import ramp
from ddtp.experiments.dataset import Trajectory, TrajectorySet
from ddtp.plant.runs import run_on_twin


def test_every_input_gets_its_output_and_a_split_and_the_seed_repeats_it(cfg):
    rate = cfg.plant.input_rate_hz
    inputs = TrajectorySet(
        [
            Trajectory(ramp([0.1, 0.1], [0.1 + 0.002 * k, 0.1], 0.3, rate), {"source": "random", "shape": "random"})
            for k in range(1, 5)
        ]
    )
    a = run_on_twin(inputs, cfg.plant, seed=3, batch_size=2, validation_fraction=0.5)
    assert a.wall_s > 0 and a.warnings == []
    assert len(a.logs) == 4
    for t_in, t_out in zip(inputs, a.logs):
        assert t_out.gamma.shape == t_in.r.shape and np.array_equal(t_out.r, t_in.r)
        assert abs(t_out.gamma[-1] - t_in.r[-1]).max() < 50e-6  # it ends near the input's end
    assert sorted(t.meta["split"] for t in a.logs) == ["train", "train", "validation", "validation"]
    b = run_on_twin(inputs, cfg.plant, seed=3, batch_size=2, validation_fraction=0.5)
    for x, y in zip(a.logs, b.logs):
        np.testing.assert_array_equal(x.gamma, y.gamma)
        assert x.meta["split"] == y.meta["split"]
