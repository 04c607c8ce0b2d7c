"""The models of Chapter 3 examined: their prediction error on held-out data (Table 3.1) and NL1's
staircase along a ramp family (Fig. 3.10).

- :func:`prediction_errors`: e = gamma - gamma_hat of each predictor on each trajectory, pooled;
  :func:`error_stats_um`: its sigma (both axes pooled, and per axis) and mu; :func:`table_3_1` on
  :func:`held_out_within`.  LM predicts through the lifted matrix G of
  :class:`ddtp.ilc.LiftedLinearGradient` (y = u(0) + G (u - u(0))), so the table also checks the
  lifted form the ILC uses against the twin.
- :func:`staircase_families`: a network's x output along u = {l, 2l, ..., h l}, l in [l0, l0 (1 +
  relative)], minus its least-squares line (:func:`ddtp.model.sensitivity.staircase`), for three
  families: the thesis's (l0 = 1 m, features ~1e4 training standard deviations, where float32
  rounding of the features is what varies), the same with the absolute positions rounded to float32
  first (a staircase of the float32 spacing at 80 m, 7.6 um: what a single-precision network fed
  absolute positions sees), and the same shape at an l0 inside the training data; per family the
  residual's span and its jumps (:func:`ddtp.model.sensitivity.count_steps`).  The thesis (l0 = 1 m)
  reads its staircase as the piecewise-linear LeakyReLU network's kinks; which explanation holds for
  the thesis's network we cannot tell.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from ddtp.errors import ArgumentError
from ddtp.model.ann import AxisANN
from ddtp.model.sensitivity import count_steps, staircase
from ddtp.reports import table_metrics

FloatArray = NDArray[np.float64]
Predictor = Callable[[FloatArray], FloatArray]
JUMP_M = 1e-7  # a staircase's step: a jump of the residual above 0.1 um


class _Trajectory(Protocol):
    r: FloatArray
    gamma: FloatArray

    def designed_acceleration(self, rate_hz: float) -> float: ...


def designed_within(
    trajectories: Iterable[_Trajectory], max_acceleration_m_s2: float, rate_hz: float
) -> list[_Trajectory]:
    """The trajectories whose input was designed with accelerations up to ``max_acceleration_m_s2``."""
    return [t for t in trajectories if t.designed_acceleration(rate_hz) <= max_acceleration_m_s2 + 1e-9]


class _TrajectorySet(Protocol):
    def select(self, **criteria: Any) -> Iterable[_Trajectory]: ...


def held_out_within(
    sets: Mapping[str, _TrajectorySet], max_acceleration_m_s2: float, rate_hz: float
) -> list[_Trajectory]:
    """Table 3.1's data: the validation trajectories (held out from every model's fit) of the logs
    ``sets`` (name -> its trajectories), in order, whose input was designed with accelerations up to
    ``max_acceleration_m_s2`` (:func:`designed_within`).

    Raises
    ------
    ArgumentError
        ``max_acceleration_m_s2``: no such trajectory.
    """
    held_out = [t for trajs in sets.values() for t in trajs.select(split="validation")]
    out = designed_within(held_out, max_acceleration_m_s2, rate_hz)
    if not out:
        raise ArgumentError(
            "max_acceleration_m_s2",
            f"no validation trajectory of {list(sets)} was designed with accelerations up to "
            f"{max_acceleration_m_s2} m/s^2",
        )
    return out


def pair_predictor(models: Sequence[AxisANN]) -> Predictor:
    """The output (N, 2) of the x and y networks for an input (N, 2), each axis from its own input."""
    return lambda r: np.column_stack([models[k].predict([r[:, k]])[0] for k in range(2)])


def prediction_errors(
    trajectories: Sequence[_Trajectory], predictors: Mapping[str, Predictor]
) -> dict[str, FloatArray]:
    """Each predictor's error e = gamma - gamma_hat (samples, 2) [m], every trajectory's concatenated."""
    errors: dict[str, list[FloatArray]] = {k: [] for k in predictors}
    for t in trajectories:
        for k, predict in predictors.items():
            errors[k].append(t.gamma - predict(t.r))
    return {k: np.concatenate(e) for k, e in errors.items()}


def error_stats_um(e: FloatArray) -> dict[str, float]:
    """sigma of an error (samples, 2), both axes pooled and per axis, and its mean mu [um]."""
    return {
        "sigma_um": float(e.std() * 1e6),
        "sigma_x_um": float(e[:, 0].std() * 1e6),
        "sigma_y_um": float(e[:, 1].std() * 1e6),
        "mu_um": float(e.mean() * 1e6),
    }


def table_3_1_rows(
    errors: Mapping[str, FloatArray], history_ms: Mapping[str, float | None], thesis: Mapping[str, Mapping[str, Any]]
) -> list[dict[str, Any]]:
    """Table 3.1: per model of ``history_ms`` (its input history, None for LM), its error's statistics
    (:func:`error_stats_um`) beside the thesis's sigma and description (``thesis[model]``)."""
    return [
        {
            "model": label,
            "history_ms": history_ms[label],
            **error_stats_um(errors[label]),
            "thesis_sigma_um": float(thesis[label]["sigma_um"]),
            "description": thesis[label]["description"],
        }
        for label in history_ms
    ]


@dataclass(frozen=True)
class PredictionTable:
    """Table 3.1 (:func:`table_3_1`): its rows, the trajectories and samples measured on, and the sigma
    of the truncated LM that the ILC's gradient uses [um]."""

    rows: list[dict[str, Any]]
    trajectories: int
    samples: int
    truncated_sigma_um: float

    def metrics(self) -> dict[str, Any]:
        """For the metrics file: the rows, the truncated LM's sigma, the trajectories and samples."""
        return {
            "rows": self.rows,
            "lm_truncated_sigma_um": self.truncated_sigma_um,
            "trajectories": self.trajectories,
            "samples": self.samples,
        }

    def logged(self) -> dict[str, float]:
        """For the run: each model's ``sigma_<model>_um`` and every numeric cell as ``table_3_1/<model>/<column>``
        (:func:`ddtp.reports.table_metrics`)."""
        sigma = {f"sigma_{r['model']}_um": r["sigma_um"] for r in self.rows}
        return sigma | table_metrics("table_3_1", self.rows, ["model"])

    def context(self) -> dict[str, Any]:
        """The table's part of ``table_3_1.md.j2``: the counts, the truncated LM's sigma, the rows as cells."""
        return {
            "trajectories": self.trajectories,
            "samples": self.samples,
            "sigma_truncated_um": self.truncated_sigma_um,
            "rows": table_3_1_cells(self.rows),
        }


def table_3_1(
    trajectories: Sequence[_Trajectory],
    lm: Predictor,
    lm_truncated: Predictor,
    nl1: Sequence[AxisANN],
    nl2: Sequence[AxisANN],
    rate_hz: float,
    thesis: Mapping[str, Mapping[str, Any]],
) -> PredictionTable:
    """Table 3.1 on ``trajectories``: LM (``lm``, every Markov parameter), NL1 and NL2 (the x and y
    networks, their history in ms at ``rate_hz``) beside ``thesis`` (model -> its sigma and description);
    ``lm_truncated``: the LM the ILC's gradient uses, whose sigma the table gives beside it."""
    errors = prediction_errors(
        trajectories, {"LM": lm, "truncated": lm_truncated, "NL1": pair_predictor(nl1), "NL2": pair_predictor(nl2)}
    )
    history = {"LM": None, "NL1": nl1[0].spec.history / rate_hz * 1e3, "NL2": nl2[0].spec.history / rate_hz * 1e3}
    return PredictionTable(
        table_3_1_rows(errors, history, thesis),
        len(trajectories),
        int(sum(len(t.r) for t in trajectories)),
        float(errors["truncated"].std() * 1e6),
    )


def table_3_1_cells(rows: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """:func:`table_3_1_rows` as table cells: the history as ``200 ms`` (an em dash for none)."""
    return [{**r, "history": "—" if r["history_ms"] is None else f"{r['history_ms']:g} ms"} for r in rows]


@dataclass(frozen=True)
class Staircase:
    """Fig. 3.10's families: label -> the residual [m] at each ``relative`` (l / l0 - 1), its jumps
    above :data:`JUMP_M` and its span [um]."""

    relative: FloatArray
    curves: dict[str, FloatArray]
    steps: dict[str, int]
    spans_um: dict[str, float]
    float32_spacing_um: float  # of float32 at the end of the thesis's ramp, u_h = h l0
    history: int  # h: the ramp u = {l, ..., h l} the network sees
    ramp_end_m: float  # h l0

    def cells(self) -> list[dict[str, Any]]:
        """One table row per family: ``family``, ``span_um`` (three significant digits), ``jumps``."""
        return [{"family": k, "span_um": f"{self.spans_um[k]:.3g}", "jumps": self.steps[k]} for k in self.curves]

    def metrics(self) -> dict[str, Any]:
        """For the metrics file: ``staircase_steps`` and ``staircase_span_um``, per family."""
        return {"staircase_steps": self.steps, "staircase_span_um": self.spans_um}

    def context(self) -> dict[str, Any]:
        """The staircase's part of ``table_3_1.md.j2``: the range of l / l0 - 1, the points, the float32
        spacing and the families as cells."""
        return {
            "relative_range": float(self.relative[-1]),
            "points": len(self.relative),
            "spacing_um": self.float32_spacing_um,
            "history": self.history,
            "ramp_end_m": self.ramp_end_m,
            "families": self.cells(),
        }


def staircase_families(
    model: AxisANN, l0_m: float, l0_in_range_m: float, relative_range: float, points: int
) -> Staircase:
    """The three families of Fig. 3.10 (see the module's docstring) for the network ``model``."""
    families = {  # label -> (l0, round absolute inputs to float32)
        f"l0 = {l0_m:g} m (thesis)": (l0_m, False),
        f"l0 = {l0_m:g} m, absolute inputs rounded to float32": (l0_m, True),
        f"l0 = {l0_in_range_m:g} m (inside the training data)": (l0_in_range_m, False),
    }
    curves, steps, spans = {}, {}, {}
    for label, (l0, f32) in families.items():
        _, dev = staircase(model, l0, relative_range, points, float32_inputs=f32)
        curves[label] = dev
        steps[label] = count_steps(dev, JUMP_M)
        spans[label] = float(np.ptp(dev) * 1e6)
    end_m = model.spec.history * l0_m
    spacing_um = float(np.spacing(np.float32(end_m)) * 1e6)
    relative = relative_range * np.linspace(0.0, 1.0, points)
    return Staircase(relative, curves, steps, spans, spacing_um, model.spec.history, end_m)
