"""Prediction error of a model on logged trajectories: e = gamma - gamma_hat (Table 2.1).

Both model kinds of Chapter 2 are scored the same way, per axis, on whole trajectories: the linear
model (2.3) simulated from rest over each input, and the per-axis ANN (2.4) over each axis's input.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ddtp.experiments.dataset import Trajectory, TrajectorySet
from ddtp.names import AXES, CH2_GROUPS

if TYPE_CHECKING:  # duck-typed: only their predict is called, so the linear model's users need no torch
    from ddtp.model.ann import AxisANN
    from ddtp.sysid import LTIModel

FloatArray = NDArray[np.float64]


def linear_errors(model: LTIModel, logs: TrajectorySet, dt_s: float) -> FloatArray:
    """e = gamma - gamma_hat of the linear model over every sample of ``logs``, (N, 2), metres."""
    return np.concatenate([t.gamma - model.predict(t.r, dt_s) for t in logs])  # type: ignore[operator]


def ann_errors(models: Mapping[str, AxisANN] | Sequence[AxisANN], logs: TrajectorySet) -> FloatArray:
    """e = gamma - gamma_hat of the x and y networks over every sample of ``logs``, (N, 2), metres."""
    pair = [models[ax] for ax in AXES] if isinstance(models, Mapping) else list(models)
    cols = []
    for k, net in enumerate(pair):
        pred = net.predict([t.r[:, k] for t in logs])
        cols.append(np.concatenate([t.gamma[:, k] - p for t, p in zip(logs, pred)]))  # type: ignore[index]
    return np.stack(cols, axis=1)


def error_stats(err: FloatArray) -> dict[str, list[float]]:
    """mu and sigma of e per axis, micrometres (Table 2.1's columns)."""
    return {"mu_um": [float(v * 1e6) for v in err.mean(axis=0)], "sigma_um": [float(v * 1e6) for v in err.std(axis=0)]}


def fit_percent(err: FloatArray, logs: TrajectorySet) -> list[float]:
    """MATLAB's simulation fit 100 (1 - ||e|| / ||gamma - mean gamma||) per axis, on the offset-free
    outputs gamma - r_0 (the data the model was identified on)."""
    g = np.concatenate([t.gamma - t.r[0] for t in logs])  # type: ignore[operator]
    return [
        float(100.0 * (1.0 - np.linalg.norm(err[:, k]) / np.linalg.norm(g[:, k] - g[:, k].mean()))) for k in range(2)
    ]


def axis_sigma_um(model: AxisANN, logs: TrajectorySet, axis: int) -> float:
    """Standard deviation of one axis's ANN prediction error on ``logs``, µm; NaN when ``logs`` is
    empty.  The network is moved to the CPU first (and stays there)."""
    if len(logs) == 0:
        return float("nan")
    import torch

    model.to(torch.device("cpu"))
    pred = model.predict([t.r[:, axis] for t in logs])
    err = np.concatenate([np.asarray(t.gamma[:, axis]) - p for t, p in zip(logs, pred)])  # type: ignore[index]
    return float(np.std(err) * 1e6)


def retraining_sigmas(
    start: Sequence[AxisANN], trained: Sequence[AxisANN], newest: TrajectorySet
) -> list[dict[str, float]]:
    """Per axis (the order of ``AXES``), how a retraining step (Sec. 2.3) did on the newest log set:
    the prediction sigma (µm) of the network it started from on the whole set (the inputs that
    network optimised, which it has not seen) and of the retrained one on the set's validation split."""
    val = newest.select(split="validation")
    return [
        {
            "sigma_start_model_on_newest_um": axis_sigma_um(before, newest, k),
            "sigma_on_newest_validation_um": axis_sigma_um(after, val, k),
        }
        for k, (before, after) in enumerate(zip(start, trained))
    ]


def accuracy_table(
    linear: LTIModel,
    ann: Sequence[AxisANN],
    logs: TrajectorySet,
    dt_s: float,
    linear_max_samples: int,
) -> tuple[dict[str, dict[str, dict[str, list[float]]]], dict[str, int]]:
    """Table 2.1's first part: mu and sigma of e (:func:`error_stats`) per model and part.

    The linear model (2.3) on what it was identified on (the random trajectories of the ``train``
    split, the first ``linear_max_samples`` samples: :meth:`TrajectorySet.first_samples`) and on
    the ``validation`` split; the ANN pair on the train and validation splits.  ``dt_s``: the
    logs' sample period.  Returns ``{model: {part: stats}}`` and the trajectory and sample counts.
    """
    train, val = logs.select(split="train"), logs.select(split="validation")
    lin_train = train.select(source="random").first_samples(linear_max_samples)
    ours = {
        "linear": {
            "train": error_stats(linear_errors(linear, lin_train, dt_s)),
            "validation": error_stats(linear_errors(linear, val, dt_s)),
        },
        "nonlinear": {"train": error_stats(ann_errors(ann, train)), "validation": error_stats(ann_errors(ann, val))},
    }
    counts = {
        "val_trajectories": len(val),
        "val_samples": val.total_samples,
        "train_trajectories": len(train),
        "linear_train_trajectories": len(lin_train),
    }
    return ours, counts


def letters_after_optimisation(
    traces: Mapping[str, FloatArray],
    linear: LTIModel,
    ann: Sequence[AxisANN],
    dt_s: float,
    letters: Sequence[str] = CH2_GROUPS["letters"],
) -> dict[str, dict[str, list[float]]]:
    """Table 2.1's letters-after-optimisation columns: :func:`error_stats` of both models on the
    optimised inputs of ``letters`` and their outputs (the traces ``<letter>/optimised/r`` and
    ``.../gamma`` of one a_max; a letter without them is left out).  ``dt_s``: the input period."""
    names = [n for n in letters if f"{n}/optimised/r" in traces]
    logs = TrajectorySet(
        [Trajectory(traces[f"{n}/optimised/r"], {"shape": n}, traces[f"{n}/optimised/gamma"]) for n in names]
    )
    return {
        "linear": error_stats(linear_errors(linear, logs, dt_s)),
        "nonlinear": error_stats(ann_errors(ann, logs)),
    }
