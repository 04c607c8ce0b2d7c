"""ddtp.model.accuracy: Table 2.1's prediction error e = gamma - gamma_hat, and the fit measure."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import known_system, toy_model
from ddtp.experiments.dataset import Trajectory, TrajectorySet
from ddtp.model.accuracy import ann_errors, error_stats, fit_percent, linear_errors

DT = 1.0 / 400.0


def _inputs(n_traj: int = 3, n: int = 300, seed: int = 0) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [0.1 + np.cumsum(rng.normal(0.0, 2e-5, (n, 2)), axis=0) for _ in range(n_traj)]


def test_linear_errors_are_the_offset_and_noise_added_to_the_models_own_output():
    m = known_system()
    rs = _inputs()
    exact = TrajectorySet([Trajectory(r, {}, m.predict(r, DT)) for r in rs])
    assert np.abs(linear_errors(m, exact, DT)).max() < 1e-15
    rng = np.random.default_rng(1)
    offset = np.array([3e-6, -5e-6])
    noisy = TrajectorySet([Trajectory(r, {}, m.predict(r, DT) + offset + rng.normal(0, 1e-6, r.shape)) for r in rs])
    err = linear_errors(m, noisy, DT)
    assert err.shape == (sum(len(r) for r in rs), 2)
    s = error_stats(err)
    np.testing.assert_allclose(s["mu_um"], [3.0, -5.0], atol=0.1)  # micrometres
    np.testing.assert_allclose(s["sigma_um"], [1.0, 1.0], rtol=0.1)


def test_ann_errors_score_each_axis_with_its_own_network():
    nx, ny = toy_model(0), toy_model(1)
    rs = _inputs(2, 200)
    logs = TrajectorySet(
        [Trajectory(r, {}, np.column_stack([nx.predict(r[:, 0])[0], ny.predict(r[:, 1])[0]])) for r in rs]
    )
    assert np.abs(ann_errors({"x": nx, "y": ny}, logs)).max() < 1e-12
    swapped = ann_errors((ny, nx), logs)  # the wrong network per axis errs
    assert np.abs(swapped).max() > 1e-7


def test_fit_percent_is_100_for_no_error_and_0_for_the_mean_predictor():
    rs = _inputs(2, 100)
    logs = TrajectorySet([Trajectory(r, {}, r + 1e-4 * np.sin(np.arange(len(r)))[:, None]) for r in rs])
    g = np.concatenate([t.gamma - t.r[0] for t in logs])
    assert fit_percent(np.zeros_like(g), logs) == pytest.approx([100.0, 100.0])
    assert fit_percent(g - g.mean(axis=0), logs) == pytest.approx([0.0, 0.0], abs=1e-9)


def test_first_samples_takes_whole_trajectories_in_order_and_offset_free_subtracts_r0():
    rs = [np.full((n, 2), float(n)) for n in (10, 20, 30)]
    logs = TrajectorySet([Trajectory(r, {"k": k}, r + 1.0) for k, r in enumerate(rs)])
    assert [t.meta["k"] for t in logs.first_samples(25)] == [0, 1]  # the second passes 25: it is kept whole
    assert [t.meta["k"] for t in logs.first_samples(10)] == [0]
    assert len(logs.first_samples(10_000)) == 3
    (r0, g0), *_ = logs.offset_free()
    assert np.all(r0 == 0.0) and np.all(g0 == 1.0)
