"""The linear model (2.3) identified from logged trajectories, scored, and the other choice of the
direct term D fitted beside it (Sec. 2.3)::

    z' = A z + B r,   gamma = C z + D r          (2.3), r, gamma in R^2, z in R^4

:func:`identify` runs :class:`~ddtp.sysid.N4SID` in discrete time at the logging rate on the
trajectories given (offset-free: each relative to its first input, the stage at rest there) and
returns the model in continuous time by the exact inverse of the zero-order hold, with its fit
(simulated from rest over each trajectory, :mod:`ddtp.model.accuracy`) on the training and validation
trajectories.  The rows of ``reports/sysid.md``'s tables are :func:`singular_value_rows`,
:func:`fit_rows` and :func:`direct_term_rows`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ddtp.errors import ArgumentError
from ddtp.experiments.dataset import TrajectorySet
from ddtp.model.accuracy import fit_percent, linear_errors
from ddtp.names import AXES
from ddtp.sysid.lti import LTIModel
from ddtp.sysid.n4sid import N4SID


@dataclass
class Identification:
    """What :func:`identify` found.

    Attributes
    ----------
    estimator
        The fitted :class:`N4SID` of the chosen D (``model_``, ``singular_values_``, ``n_samples_``).
    model
        Its continuous-time model (2.3), with the method and data in its ``info``.
    metrics
        ``n4sid_s`` (the fit's wall time), ``training_points``, ``points_per_s``, ``stable``,
        ``poles_hz`` (sorted |p| / 2 pi), ``train_sigma_um``, ``val_sigma_um``, ``val_mu_um``,
        ``val_fit_percent`` (per axis) and ``direct_term`` (both choices of D: ``feedthrough``,
        ``max_abs_d``, ``val_sigma_um``; estimated first).
    """

    estimator: N4SID
    model: LTIModel
    metrics: dict[str, Any]


def identify(
    train: TrajectorySet,
    validation: TrajectorySet,
    order: int,
    block_rows: int,
    focus: str,
    rate_hz: float,
    feedthrough: bool,
    singular_values_kept: int,
) -> Identification:
    """N4SID of ``order`` on ``train`` (with outputs), scored on ``train`` and ``validation``; the
    other choice of D is fitted on the same data and scored on ``validation`` for comparison only.

    Parameters
    ----------
    train, validation
        Logged trajectories (r and gamma, (n_k, 2) in metres) sampled at ``rate_hz``.
    order, block_rows, focus, feedthrough
        :class:`N4SID`'s n, i, focus and whether D is estimated (``False``: D = 0).
    singular_values_kept
        How many of the singular values the model's ``info`` keeps.
    """
    if len(train) == 0 or len(validation) == 0:
        raise ArgumentError("train" if len(train) == 0 else "validation", "holds no trajectory")
    dt_s = 1.0 / rate_hz
    t0 = time.perf_counter()
    est = N4SID(order, block_rows, focus, dt_s, feedthrough).fit(train.offset_free())
    fit_s = time.perf_counter() - t0
    err_tr = linear_errors(LTIModel.from_discrete(est.model_), train, dt_s)
    err_va = linear_errors(LTIModel.from_discrete(est.model_), validation, dt_s)
    other = N4SID(order, block_rows, focus, dt_s, not feedthrough).fit(train.offset_free())
    direct_term = [
        {
            "feedthrough": e.feedthrough,
            "max_abs_d": float(np.abs(e.model_.D).max()),
            "val_sigma_um": [
                float(v * 1e6) for v in linear_errors(LTIModel.from_discrete(e.model_), validation, dt_s).std(axis=0)
            ],
        }
        for e in sorted((est, other), key=lambda e: not e.feedthrough)
    ]
    info = {
        "method": f"N4SID (MOESP weighting, focus={focus}, {'D estimated' if feedthrough else 'D = 0'}), "
        f"block rows {block_rows}",
        "sample_rate_hz": rate_hz,
        "training_points": est.n_samples_,
        "training_trajectories": len(train),
        "singular_values": est.singular_values_[:singular_values_kept].tolist(),
        "discrete_stable": est.model_.is_stable(),
    }
    model = LTIModel.from_discrete(est.model_, info)
    metrics = {
        "n4sid_s": fit_s,
        "training_points": est.n_samples_,
        "points_per_s": est.n_samples_ / fit_s,
        "stable": model.is_stable(),
        "poles_hz": sorted(float(abs(p) / (2 * np.pi)) for p in model.poles()),
        "train_sigma_um": [float(s * 1e6) for s in err_tr.std(axis=0)],
        "val_sigma_um": [float(s * 1e6) for s in err_va.std(axis=0)],
        "val_mu_um": [float(s * 1e6) for s in err_va.mean(axis=0)],
        "val_fit_percent": fit_percent(err_va, validation),
        "direct_term": direct_term,
    }
    return Identification(est, model, metrics)


def run_metrics(metrics: dict[str, Any]) -> dict[str, float]:
    """The MLflow metrics of :func:`identify`'s ``metrics``: ``n4sid_s``, ``training_points``,
    ``stable`` (1 or 0) and, per axis, ``train_sigma_um_<axis>``, ``val_sigma_um_<axis>``,
    ``val_fit_percent_<axis>``."""
    out = {k: float(metrics[k]) for k in ("n4sid_s", "training_points", "stable")}
    for key in ("train_sigma_um", "val_sigma_um", "val_fit_percent"):
        out |= {f"{key}_{ax}": metrics[key][k] for k, ax in enumerate(AXES)}
    return out


def singular_value_rows(singular_values: NDArray[np.float64]) -> list[dict[str, Any]]:
    """k, sigma_k and sigma_k / sigma_1 of the singular values given (the order choice)."""
    sv = singular_values
    return [{"k": k + 1, "singular value": float(v), "σ_k / σ_1": float(v / sv[0])} for k, v in enumerate(sv)]


def fit_rows(metrics: dict[str, Any]) -> list[dict[str, Any]]:
    """Per axis, :func:`identify`'s training sigma and validation mu, sigma and fit."""
    return [
        {
            "axis": a,
            "train σ [µm]": metrics["train_sigma_um"][k],
            "validation μ [µm]": metrics["val_mu_um"][k],
            "validation σ [µm]": metrics["val_sigma_um"][k],
            "validation fit [%]": metrics["val_fit_percent"][k],
        }
        for k, a in enumerate(AXES)
    ]


def direct_term_rows(direct_term: list[dict[str, Any]], feedthrough: bool) -> list[dict[str, Any]]:
    """Both choices of D (:func:`identify`'s ``direct_term``), the one used (``feedthrough``) marked."""
    return [
        {
            "D": "estimated" if v["feedthrough"] else "0",
            "used": "yes" if v["feedthrough"] == feedthrough else "no",
            "largest D_ij (abs)": v["max_abs_d"],
            "validation σ x [µm]": v["val_sigma_um"][0],
            "validation σ y [µm]": v["val_sigma_um"][1],
        }
        for v in direct_term
    ]
