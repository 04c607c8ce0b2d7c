"""ddtp.model.accuracy: Table 2.1's prediction error e = gamma - gamma_hat, and the fit measure."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import known_system, toy_model
from ddtp.experiments.dataset import Trajectory, TrajectorySet
from ddtp.model.accuracy import (
    accuracy_table,
    ann_errors,
    axis_sigma_um,
    error_stats,
    fit_percent,
    letters_after_optimisation,
    linear_errors,
    retraining_sigmas,
)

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


def _ann_logs(nx, ny, offsets, splits, seed=0):
    """Trajectories whose outputs are the networks' own plus a constant offset per trajectory (m)."""
    out = []
    for k, (off, split) in enumerate(zip(offsets, splits)):
        r = _inputs(1, 150, seed + k)[0]
        g = np.column_stack([nx.predict(r[:, 0])[0], ny.predict(r[:, 1])[0]]) + off
        out.append(Trajectory(r, {"split": split, "source": "random"}, g))
    return TrajectorySet(out)


def test_axis_sigma_is_the_spread_of_the_error_in_micrometres():
    nx, ny = toy_model(0), toy_model(1)
    logs = _ann_logs(nx, ny, [0.0, 2e-6], ["train", "train"])  # errors 0 and 2 um, 150 samples each
    assert axis_sigma_um(nx, logs, 0) == pytest.approx(1.0, abs=1e-6)
    assert axis_sigma_um(ny, logs, 1) == pytest.approx(1.0, abs=1e-6)
    assert axis_sigma_um(nx, logs, 1) > 1.5  # the x network on the y column errs
    assert np.isnan(axis_sigma_um(nx, TrajectorySet([]), 0))


def test_retraining_sigmas_score_the_start_on_the_whole_set_and_the_new_one_on_its_validation():
    nx, ny = toy_model(0), toy_model(1)
    newest = _ann_logs(nx, ny, [0.0, 4e-6, 1e-6, 3e-6], ["train", "train", "validation", "validation"])
    (x, y) = retraining_sigmas((nx, ny), (nx, ny), newest)
    assert x["sigma_on_newest_validation_um"] == pytest.approx(1.0, abs=1e-6)  # offsets 1 and 3 um
    assert y["sigma_start_model_on_newest_um"] == pytest.approx(np.std([0, 4, 1, 3]), abs=1e-6)


def test_accuracy_table_scores_the_linear_model_on_what_it_was_fitted_on():
    m = known_system()
    rs = _inputs(4, 200)
    meta = [("train", "random"), ("train", "regular"), ("validation", "random"), ("train", "random")]
    offsets = [1e-6, 50e-6, 3e-6, 7e-6]  # the regular train trajectory errs most: the linear model never sees it
    logs = TrajectorySet(
        [Trajectory(r, {"split": sp, "source": so}, m.predict(r, DT) + o) for r, (sp, so), o in zip(rs, meta, offsets)]
    )
    ann = _ExactLinear(m)
    ours, counts = accuracy_table(m, (ann.axis(0), ann.axis(1)), logs, DT, linear_max_samples=150)
    assert ours["linear"]["train"]["mu_um"] == pytest.approx([1.0, 1.0])  # only the first random one (200 >= 150)
    assert ours["linear"]["validation"]["mu_um"] == pytest.approx([3.0, 3.0])
    assert ours["nonlinear"]["train"]["mu_um"] == pytest.approx([(1 + 50 + 7) / 3] * 2)
    assert counts == {
        "val_trajectories": 1,
        "val_samples": 200,
        "train_trajectories": 3,
        "linear_train_trajectories": 1,
    }


class _ExactLinear:
    """Stands in for an ANN pair: each axis predicts what the linear model does on that axis."""

    def __init__(self, model):
        self.model = model

    def axis(self, k):
        outer = self

        class Axis:
            def predict(self, rs):
                return [outer._column(r, k) for r in rs]

        return Axis()

    def _column(self, r_axis, k):
        r = np.zeros((len(r_axis), 2))
        r[:, k] = r_axis
        return self.model.predict(r, DT)[:, k]


def test_letters_after_optimisation_scores_the_letters_in_the_traces():
    m = known_system()
    r = _inputs(1, 200)[0]
    traces = {"letter_r/optimised/r": r, "letter_r/optimised/gamma": m.predict(r, DT) + 2e-6, "airfoil/optimised/r": r}
    zero = np.zeros((len(r), 2))
    after = letters_after_optimisation(traces, m, (_Const(zero[:, 0]), _Const(zero[:, 1])), DT)
    assert after["linear"]["mu_um"] == pytest.approx([2.0, 2.0]) and after["linear"]["sigma_um"] == pytest.approx(
        [0, 0], abs=1e-9
    )
    gamma = traces["letter_r/optimised/gamma"]
    assert after["nonlinear"]["mu_um"] == pytest.approx(list(gamma.mean(axis=0) * 1e6))


class _Const:
    def __init__(self, value):
        self.value = value

    def predict(self, rs):
        return [self.value for _ in rs]
