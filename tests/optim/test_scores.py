"""ddtp.optim.scores: the ANN's prediction σ, Table 2.2's rows and the retraining cycle's σ, from the
results files' contents, against hand-made answers."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from ddtp.errors import DataError
from ddtp.optim.scores import (
    ann_sigma_curves,
    load_metrics,
    load_results,
    pooled_prediction_sigma_um,
    prediction_sigma_um,
    retraining_sigma_rows,
    table_2_2_rows,
)


def model(offset_m):
    """A model whose prediction is its input plus ``offset_m``."""
    return SimpleNamespace(predict=lambda rs: [np.asarray(r) + offset_m for r in rs])


def test_prediction_sigma_is_the_spread_of_the_error_per_axis_and_pooled():
    models = (model(0.0), model(1e-6))
    r = np.zeros((4, 2))
    gamma = np.array([[1e-6, 1e-6], [-1e-6, 1e-6], [1e-6, 1e-6], [-1e-6, 1e-6]])  # x: ±1 µm; y: exactly predicted
    assert prediction_sigma_um(models, r, gamma) == {"x": pytest.approx(1.0), "y": pytest.approx(0.0)}
    # pooled over both axes of both pairs: errors ±1 µm (x) and 0 (y) -> sigma sqrt(1/2)
    assert pooled_prediction_sigma_um(models, [(r, gamma), (r, gamma)]) == pytest.approx(np.sqrt(0.5))
    assert np.isnan(pooled_prediction_sigma_um(models, []))


def case(imp, duration=0.5, success=True, sigma=None):
    norms = {
        k: {"L2_um": v} for k, v in {"optimised": 5.0, "baseline": 50.0, "stage1": 40.0, "kinematic": 45.0}.items()
    }
    c = {
        "duration_s": duration,
        "kinematic_duration_s": 0.61234,
        "solve_s": 2.5,
        "success": success,
        "improvement_pct": {"L1_um": imp, "L2_um": imp + 1, "Linf_um": imp + 2},
        "twin_um": norms,
    }
    if sigma:
        c["ann_sigma_um"] = sigma
    return c


def test_table_2_2_rows_put_the_thesis_beside_ours():
    results = {
        1.0: {"model": "models/ann/nl2_gen3", "cases": {"letter_r": case(80.0), "airfoil": case(70.0, success=False)}},
        3: {"model": "models/ann/nl2_gen3", "cases": {"letter_r": case(-1.0, duration=0.4236)}},
    }
    thesis = [{"shape": "letter_r", "a_max": 1, "time_s": 0.807, "L1": 93, "L2": 92, "Linf": 84}]
    rows, improve = table_2_2_rows(results, thesis)
    assert not improve  # letter r at a_max 3 is worse in L1
    first, airfoil, third = rows
    assert (first["shape"], first["a_max"], first["T s"], first["T thesis"]) == ("letter_r", "1", "0.500", "0.807")
    assert (first["L1 %"], first["L2 %"], first["L∞ %"]) == (80.0, 81.0, 82.0)
    assert (first["L1 thesis"], first["L2 thesis"], first["L∞ thesis"]) == (93, 92, 84)
    assert airfoil["T thesis"] is None and airfoil["L2 thesis"] is None and airfoil["converged"] == "no"
    assert third["a_max"] == "3" and third["T s"] == "0.424" and third["T kinematic s"] == "0.612"
    assert (first["L2 opt µm"], first["L2 base µm"], first["L2 stage 1 µm"], first["L2 kinematic µm"]) == (
        5,
        50,
        40,
        45,
    )
    assert table_2_2_rows({1.0: {"cases": {"r": case(1.0)}}}, [])[1]


def test_retraining_rows_per_generation_then_the_test_shapes():
    training = {2: {"newest_set": "gen2", "x": {"sigma_start_model_on_newest_um": 7.0}, "y": {}}}
    results = {
        1.0: {
            "model": "models/ann/nl2_gen3",
            "cases": {"a": case(1.0, sigma={"x": 2.0, "y": 4.0}), "b": case(1.0, sigma={"x": 4.0, "y": 6.0})},
        },
        3.0: {"model": "models/ann/nl2_gen3", "cases": {"a": case(1.0)}},  # no sigma: no row
    }
    rows = retraining_sigma_rows(training, results)
    assert rows == [
        {"model": "gen 1", "on": "training shapes it optimised (gen2)", "σ x µm": 7.0, "σ y µm": None},
        {"model": "gen 3", "on": "test shapes it optimised, a_max 1", "σ x µm": 3.0, "σ y µm": 5.0},
    ]


def test_fig_2_6_curves_pool_each_group_at_each_a_max():
    models = (model(0.0), model(0.0))
    r = np.zeros((4, 2))
    spread = np.array([[1e-6, 1e-6], [-1e-6, -1e-6], [1e-6, 1e-6], [-1e-6, -1e-6]])  # ±1 µm on both axes
    sweep = {
        0.5: {"a/optimised/r": r, "a/optimised/gamma": spread, "b/optimised/r": r, "b/optimised/gamma": 3 * spread},
        2.0: {"a/optimised/r": r, "a/optimised/gamma": 2 * spread},
    }
    curves = ann_sigma_curves(models, sweep, {"ab": ("a", "b"), "b": ("b",)})
    # pooled ±1 and ±3 µm in equal numbers: sigma sqrt((1 + 9) / 2); b is not in the run at 2.0
    assert curves["ab"] == [pytest.approx(np.sqrt(5.0)), pytest.approx(2.0)]
    assert curves["b"][0] == pytest.approx(3.0) and np.isnan(curves["b"][1])


def test_results_are_read_by_a_max_once_each_and_a_missing_run_is_named(tmp_path):
    np.savez(tmp_path / "a_max_1.npz", x=np.array(1.0))
    np.savez(tmp_path / "a_max_0.3.npz", x=np.array(0.3))
    results = load_results(tmp_path, [1.0, 0.3, 1.0])
    assert list(results) == [1.0, 0.3] and float(results[0.3]["x"]) == 0.3
    with pytest.raises(DataError, match=r"a_max_2\.npz.*ch2_results stage at a_max 2 m/s\^2 first"):
        load_results(tmp_path, [1.0, 2.0])


def test_metrics_are_read_by_a_max_once_each_and_a_missing_run_is_named(tmp_path):
    (tmp_path / "ch2_results_a_max_3.json").write_text('{"model": "nl2_gen3", "a_max": 3.0}')
    (tmp_path / "ch2_results_a_max_1.json").write_text('{"model": "nl2_gen3", "a_max": 1.0}')
    metrics = load_metrics(tmp_path, [3.0, 1.0, 3.0])
    assert list(metrics) == [3.0, 1.0] and metrics[1.0]["a_max"] == 1.0
    with pytest.raises(DataError, match=r"ch2_results_a_max_0\.1\.json.*at a_max 0\.1 m/s\^2 first"):
        load_metrics(tmp_path, [1.0, 0.1])
