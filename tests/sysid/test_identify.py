"""ddtp.sysid.identify: the linear model (2.3) recovered from trajectories of a known system, both
choices of D scored, and the rows of reports/sysid.md."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal

from conftest import known_system
from ddtp.errors import ArgumentError
from ddtp.experiments.dataset import Trajectory, TrajectorySet
from ddtp.sysid.identify import direct_term_rows, fit_rows, identify, run_metrics, singular_value_rows

RATE_HZ = 400.0


def logs(count: int, n: int, seed: int) -> TrajectorySet:
    """Inputs from rest at an offset r_0, outputs of the known system plus 0.1 um noise."""
    rng = np.random.default_rng(seed)
    d = known_system().discretize(1 / RATE_HZ)
    out = []
    for _ in range(count):
        u = scipy.signal.lfilter([0.05], [1, -0.95], rng.standard_normal((n, 2)), axis=0) * 1e-3
        u[:20] = 0.0  # at rest first
        r0 = np.array([0.1, 0.12])
        y = d.simulate(u) + 1e-7 * rng.standard_normal((n, 2))
        out.append(Trajectory(r0 + u, {"source": "random", "shape": "random"}, r0 + y))
    return TrajectorySet(out)


@pytest.fixture(scope="module")
def found():
    return identify(logs(4, 2000, 1), logs(2, 2000, 2), 4, 15, "simulation", RATE_HZ, False, 8)


def test_recovers_the_known_poles_and_fits_the_validation_data(found):
    m = found.metrics
    assert m["stable"] and found.model.is_stable()
    np.testing.assert_allclose(m["poles_hz"], [6.0, 6.0, 9.0, 9.0], rtol=0.02)  # |p| / 2 pi = the natural frequency
    assert min(m["val_fit_percent"]) > 99.0 and max(m["val_sigma_um"]) < 1.0
    assert m["training_points"] == 4 * 2000 and m["points_per_s"] == pytest.approx(8000 / m["n4sid_s"])
    assert found.model.info["sample_rate_hz"] == RATE_HZ and len(found.model.info["singular_values"]) == 8


def test_both_choices_of_d_are_fitted_estimated_first(found):
    est, zero = found.metrics["direct_term"]
    assert est["feedthrough"] is True and zero["feedthrough"] is False
    assert zero["max_abs_d"] == 0.0 and est["max_abs_d"] > 0.0
    rows = direct_term_rows(found.metrics["direct_term"], feedthrough=False)
    assert [(r["D"], r["used"]) for r in rows] == [("estimated", "no"), ("0", "yes")]


def test_report_rows(found):
    sv = found.estimator.singular_values_[:5]
    rows = singular_value_rows(sv)
    assert [r["k"] for r in rows] == [1, 2, 3, 4, 5] and rows[0]["σ_k / σ_1"] == 1.0
    assert all(a["σ_k / σ_1"] >= b["σ_k / σ_1"] for a, b in zip(rows, rows[1:]))
    fit = fit_rows(found.metrics)
    assert [r["axis"] for r in fit] == ["x", "y"] and fit[1]["validation fit [%]"] == found.metrics["val_fit_percent"][
        1
    ]


def test_an_empty_split_is_refused():
    with pytest.raises(ArgumentError, match="validation"):
        identify(logs(1, 500, 0), TrajectorySet([]), 4, 15, "simulation", RATE_HZ, False, 8)


def test_run_metrics_are_the_fits_scalars_and_its_per_axis_numbers():
    metrics = {
        "n4sid_s": 1.5,
        "training_points": 8000,
        "stable": True,
        "train_sigma_um": [1.0, 2.0],
        "val_sigma_um": [3.0, 4.0],
        "val_fit_percent": [99.0, 98.0],
        "direct_term": [],
    }
    assert run_metrics(metrics) == {
        "n4sid_s": 1.5,
        "training_points": 8000.0,
        "stable": 1.0,
        "train_sigma_um_x": 1.0,
        "train_sigma_um_y": 2.0,
        "val_sigma_um_x": 3.0,
        "val_sigma_um_y": 4.0,
        "val_fit_percent_x": 99.0,
        "val_fit_percent_y": 98.0,
    }
