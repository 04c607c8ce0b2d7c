"""ddtp.model.train: the per-axis jobs cut from logged trajectories, the summary of a training run,
the checkpoints it writes and the per-epoch metric names."""

from __future__ import annotations

import dataclasses

import numpy as np

from conftest import toy_model
from ddtp.experiments.dataset import Trajectory, TrajectorySet
from ddtp.model.ann import AxisANN
from ddtp.model.train import (
    CLOCK_KEYS,
    TrainResult,
    axis_jobs,
    epoch_metrics,
    save_checkpoints,
    training_summary,
)


def _set(n: int, offset: float) -> TrajectorySet:
    return TrajectorySet(
        [
            Trajectory(np.column_stack([np.arange(5.0), -np.arange(5.0)]) + k + offset, {}, np.ones((5, 2)) * k)
            for k in range(n)
        ]
    )


def test_axis_jobs_give_each_axis_its_column_and_its_starting_network():
    spec = toy_model().spec
    train, val = _set(3, 0.0), _set(2, 100.0)
    start = (toy_model(0), toy_model(1))
    x, y = axis_jobs(spec, train, val, start)
    assert (x.spec.axis, y.spec.axis) == ("x", "y") and spec.axis == "x" and x.spec.history == spec.history
    assert len(x.train_inputs) == 3 and len(y.val_outputs) == 2
    np.testing.assert_array_equal(y.train_inputs[2], -np.arange(5.0) + 2)  # column 1 of r
    np.testing.assert_array_equal(x.val_inputs[1], np.arange(5.0) + 101)
    np.testing.assert_array_equal(y.train_outputs[1], np.ones(5))
    assert x.init is start[0] and y.init is start[1]
    assert [j.init for j in axis_jobs(spec, train, val)] == [None, None]


def _result() -> TrainResult:
    epochs = [{"train_loss": 0.5, "val_sigma_um": 9.0}, {"train_loss": 0.25, "val_sigma_um": 7.5}]
    return TrainResult(toy_model(), epochs, samples_per_s=1e5, epoch_s=2.0, train_windows=40, best_epoch=2)


def test_training_summary_holds_the_curve_and_the_weight_count():
    s = training_summary(_result())
    assert s["val_sigma_um_per_epoch"] == [9.0, 7.5] and s["best_val_sigma_um"] == 7.5
    assert s["weights"] == (16 * 16 + 16) + (8 * 16 + 8) + (8 + 1)  # the toy net: 16 inputs -> 16 -> 8 -> 1
    assert s["epochs"] == 2 and s["final_train_loss"] == 0.25 and s["epoch_s"] == 2.0


def test_checkpoints_keep_the_summary_less_the_clock(tmp_path):
    a, y = toy_model(0), toy_model(1)
    y.spec = dataclasses.replace(y.spec, axis="y")
    summary = {ax: {**training_summary(_result()), "axis": ax} for ax in ("x", "y")}
    files = save_checkpoints({"x": a, "y": y}, summary, tmp_path)
    assert files == [tmp_path / "x.pt", tmp_path / "y.pt"]
    training = AxisANN.load(tmp_path / "y.pt").info["training"]
    assert training["axis"] == "y" and training["weights"] == summary["y"]["weights"]
    assert not set(CLOCK_KEYS) & set(training) and "epoch_s" in summary["y"]
    first = (tmp_path / "x.pt").read_bytes()
    summary["x"]["epoch_s"] = 99.0  # a slower rerun writes the same bytes
    save_checkpoints({"x": a}, summary, tmp_path)
    assert (tmp_path / "x.pt").read_bytes() == first


def test_epoch_metrics_name_each_value_by_its_axis():
    logged = []
    on_epoch = epoch_metrics(lambda values, step: logged.append((values, step)))
    on_epoch("y", 2, {"val_sigma_um": 3.0, "train_loss": 0.1})
    assert logged == [({"y_val_sigma_um": 3.0, "y_train_loss": 0.1}, 2)]
