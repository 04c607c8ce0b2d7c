"""ddtp.ilc.campaign: a campaign's plan, its noise streams and its jobs (seed-major, common random numbers), its
starts read from their file, a run's metrics."""

from __future__ import annotations

import numpy as np
import pytest

from ddtp.errors import DataError
from ddtp.ilc.campaign import ModelProcess, TrialRun, campaign_jobs, campaign_plan, noise_stream, read_starts
from ddtp.ilc.settings import ILCSettings
from ddtp.io import write_npz


def test_the_plan_nests_gradients_then_starts_then_rates():
    assert campaign_plan(["lm", "nl1"], ["stage1", "constant_speed"], [0.2, 0.5]) == [
        ("lm", "stage1", 0.2),
        ("lm", "stage1", 0.5),
        ("lm", "constant_speed", 0.2),
        ("lm", "constant_speed", 0.5),
        ("nl1", "stage1", 0.2),
        ("nl1", "stage1", 0.5),
        ("nl1", "constant_speed", 0.2),
        ("nl1", "constant_speed", 0.5),
    ]


def test_a_noise_stream_is_the_child_of_the_process_seed():
    a, b = noise_stream(11, 0).normal(size=5), noise_stream(11, 0).normal(size=5)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, noise_stream(11, 1).normal(size=5)) and not np.allclose(
        a, noise_stream(12, 0).normal(size=5)
    )
    child = np.random.SeedSequence(11).spawn(2)[1]  # the s-th child of the seed sequence, as spawn makes it
    np.testing.assert_array_equal(noise_stream(11, 1).normal(size=5), np.random.default_rng(child).normal(size=5))


def test_the_jobs_are_seed_major_and_share_each_seeds_noise():
    settings = ILCSettings(rate_hz=400.0, workspace_m=(0.0, 1.0, 0.0, 1.0), c=0.5, max_iterations=20)
    plan = [("lm", "stage1", 0.2), ("nl1", "constant_speed", 0.9)]
    starts = {"stage1": (np.ones((3, 2)), np.zeros((3, 2))), "constant_speed": (2 * np.ones((3, 2)), None)}
    models = {"lm": "LM model", "nl1": "NL1 model"}
    jobs = campaign_jobs(
        plan, [3, 4], starts, models, settings, 7, lambda rng: ModelProcess(lambda u: u, 1e-6, rng), process_seed=11
    )
    assert len(jobs) == 4 and [j.model for j in jobs] == ["LM model", "NL1 model"] * 2
    assert [j.settings.c for j in jobs] == [0.2, 0.9, 0.2, 0.9]
    assert all(j.settings.max_iterations == 7 == j.iterations and j.settings.rate_hz == 400.0 for j in jobs)
    assert settings.c == 0.5 and settings.max_iterations == 20  # the campaign's settings untouched
    assert jobs[1].target is starts["constant_speed"][0] and jobs[1].u0 is None
    u = np.zeros((3, 2))
    w = [j.process(u) for j in jobs]  # job k * 2 + j runs on seed k's stream: the runs of a seed see the same noise
    np.testing.assert_array_equal(w[0], w[1])
    np.testing.assert_array_equal(w[2], w[3])
    assert not np.allclose(w[0], w[2])
    np.testing.assert_array_equal(w[2], noise_stream(11, 4).normal(0.0, 1e-6, size=(3, 2)))


def test_a_trial_runs_metrics():
    res = TrialRun(rms_um=[12.0, 5.0, 3.0])
    assert res.metrics() == {"rms_before_um": 12.0, "rms_after_um": 3.0, "reduction": 4.0}


def test_the_starts_of_a_campaign_from_its_file(tmp_path):
    xi, u0 = np.ones((3, 2)), np.zeros((3, 2))
    write_npz(tmp_path / "inits.npz", **{"main/stage1/target": xi, "main/stage1/u0": u0, "short/stage1/u0": u0})
    starts = read_starts(tmp_path / "inits.npz", "main", ["stage1"], writer="ilc_inits")
    assert list(starts) == ["stage1"]
    np.testing.assert_array_equal(starts["stage1"][0], xi)
    np.testing.assert_array_equal(starts["stage1"][1], u0)
    with pytest.raises(DataError, match=r"holds no initial input main/constant_speed \(rerun ilc_inits"):
        read_starts(tmp_path / "inits.npz", "main", ["stage1", "constant_speed"], writer="ilc_inits")
    with pytest.raises(DataError, match=r"nope\.npz.*written by ilc_inits"):
        read_starts(tmp_path / "nope.npz", "main", ["stage1"], writer="ilc_inits")
