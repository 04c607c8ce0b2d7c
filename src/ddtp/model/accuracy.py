"""Prediction error of a model on logged trajectories: e = gamma - gamma_hat (Table 2.1).

Both model kinds of Chapter 2 are scored the same way, per axis, on whole trajectories: the linear
model (2.3) simulated from rest over each input, and the per-axis ANN (2.4) over each axis's input.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ddtp.experiments.dataset import TrajectorySet
from ddtp.names import AXES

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
