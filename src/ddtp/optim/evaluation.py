"""The experimental results of Sec. 2.5: a two-stage result scored on the twin against its baselines
(Table 2.2's rows), and the ANN's prediction error on the inputs it optimised (Fig. 2.6).

Per shape, four inputs, each with the same held tail after the end (:func:`evaluation_inputs`):

- ``optimised``: the two-stage input;
- ``stage1``: stage 1's input alone (resampled to the input rate, projected onto the input limits);
- ``baseline``: the non-optimised input of the same duration T, r(t) = Xi(t S / T), projected onto the
  input limits (:func:`ddtp.optim.two_stage.constant_speed_input`);
- ``kinematic``: the model-free time-optimal traversal under the same a_max and v_max, with its own
  duration.

Deviation norms L1, L2, L_inf (2.11) use the exact point-to-segment distance to the contour.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ddtp.config.schema import OptimConfig, PlantConfig
from ddtp.errors import ArgumentError, PlantLimitError
from ddtp.geometry.contour import Contour, deviation_norms
from ddtp.geometry.kinematics import KinematicProfile, time_optimal_profile
from ddtp.geometry.references import constant_speed, from_profile
from ddtp.model.ann import AxisANN
from ddtp.optim.scores import prediction_sigma_um
from ddtp.optim.tradeoff import tradeoff
from ddtp.optim.two_stage import TwoStageResult, constant_speed_input, hold

FloatArray = NDArray[np.float64]
KINEMATIC_DS_M = 2e-5  # the kinematic traversal's path step


def evaluation_inputs(
    res: TwoStageResult, cfg: OptimConfig, plant: PlantConfig
) -> tuple[dict[str, FloatArray], KinematicProfile]:
    """The four inputs of one shape (``optimised``, ``stage1``, ``baseline``, ``kinematic``, in this
    order; (M_k, 2) metres, each with the held tail) and the kinematic time-optimal profile."""
    contour = res.contour
    prof = time_optimal_profile(contour, cfg.a_max_m_s2, cfg.v_max_m_s, ds=KINEMATIC_DS_M)
    inputs = {
        "optimised": res.r_m,
        "stage1": hold(res.r_stage1_m, res.settle),
        "baseline": constant_speed_input(contour, res.duration_s, cfg, plant),
        "kinematic": hold(from_profile(contour, prof, res.rate_hz), res.settle),
    }
    return inputs, prof


def evaluate_case(
    res: TwoStageResult,
    inputs: Mapping[str, FloatArray],
    outputs: Sequence[FloatArray],
    profile: KinematicProfile,
    models: Sequence[AxisANN],
) -> tuple[dict[str, Any], dict[str, FloatArray]]:
    """One shape's results from its inputs (:func:`evaluation_inputs`) and their ``outputs`` on the twin,
    in the same order: the case (times, solver summary, deviation norms in µm on the twin and of the
    ANN's prediction, the prediction σ per axis, the improvement over the baseline in percent per norm)
    and its traces (``<kind>/r``, ``<kind>/gamma``, ``xi_bar``, ``optimised/predicted``, ``duration_s``,
    ``kinematic_duration_s``; without the shape's prefix).  ``res`` must hold a stage-2 solution."""
    if res.stage2 is None:
        raise ArgumentError("res", "holds no stage-2 solution (optimise it with the models)")
    contour = res.contour
    case: dict[str, Any] = {
        "duration_s": res.duration_s,
        "kinematic_duration_s": profile.duration,
        "solve_s": res.wall_s,
        **res.summary(),
        "twin_um": {},
        "predicted_um": {},
    }
    traces: dict[str, FloatArray] = {}
    for (kind, r), g in zip(inputs.items(), outputs):
        case["twin_um"][kind] = deviation_norms(contour, g).as_um()
        traces[f"{kind}/r"] = r
        traces[f"{kind}/gamma"] = g
    case["predicted_um"]["optimised"] = deviation_norms(contour, res.stage2.gamma_m).as_um()
    # the ANN's prediction error on the optimised input it produced (Fig. 2.6: sigma vs a_max)
    case["ann_sigma_um"] = prediction_sigma_um(models, inputs["optimised"], outputs[0])
    base, opt = case["twin_um"]["baseline"], case["twin_um"]["optimised"]
    case["improvement_pct"] = {k: 100.0 * (1.0 - opt[k] / base[k]) for k in base}
    traces["xi_bar"] = res.xi_bar_m
    traces["optimised/predicted"] = res.stage2.gamma_m  # the ANN's prediction, same samples
    traces["duration_s"] = np.array(res.duration_s)
    traces["kinematic_duration_s"] = np.array(profile.duration)
    return case, traces


def evaluate_on_twin(
    names: Sequence[str],
    results: Sequence[TwoStageResult],
    cfg: OptimConfig,
    plant: PlantConfig,
    twin: Any,
    rng: np.random.Generator,
    models: Sequence[AxisANN],
) -> tuple[dict[str, dict[str, Any]], dict[str, FloatArray]]:
    """Each named shape's two-stage result scored on the twin, shape by shape in order with one noise
    stream ``rng``: its four inputs (:func:`evaluation_inputs`) run on ``twin`` (a
    :class:`ddtp.plant.StageTwin`) as ``<shape> <kind>``, then :func:`evaluate_case`.  Returns the cases
    by shape and all traces, keyed ``<shape>/<trace>``."""
    cases: dict[str, dict[str, Any]] = {}
    traces: dict[str, FloatArray] = {}
    for name, res in zip(names, results):
        inputs, prof = evaluation_inputs(res, cfg, plant)
        outs = twin.run(list(inputs.values()), rng, names=[f"{name} {k}" for k in inputs])
        cases[name], shape_traces = evaluate_case(res, inputs, outs, prof, models)
        traces.update({f"{name}/{k}": v for k, v in shape_traces.items()})
    return cases, traces


def case_metrics(cases: Mapping[str, Mapping[str, Any]]) -> dict[str, float]:
    """The headline numbers of each case, flat for a tracking run: ``<shape>_T_s``,
    ``<shape>_L2_optimised_um`` and ``<shape>_L2_baseline_um`` (on the twin)."""
    out: dict[str, float] = {}
    for name, c in cases.items():
        out[f"{name}_T_s"] = c["duration_s"]
        out[f"{name}_L2_optimised_um"] = c["twin_um"]["optimised"]["L2_um"]
        out[f"{name}_L2_baseline_um"] = c["twin_um"]["baseline"]["L2_um"]
    return out


def all_improve(cases: Mapping[str, Mapping[str, Any]]) -> bool:
    """Whether every case's optimised input improves every norm over its baseline."""
    return all(v > 0 for c in cases.values() for v in c["improvement_pct"].values())


def twin_against_baseline(res: TwoStageResult, twin: Any, rng: np.random.Generator) -> dict[str, Any]:
    """A user's part on the twin: the deviation norms (2.11, µm) of the optimised input and of the raw
    constant-speed baseline of the same duration (with the held tail), run in that order with ``rng``.

    ``twin`` is a :class:`ddtp.plant.StageTwin`.  The baseline is for comparison only: where the
    machine refuses it (:class:`~ddtp.errors.PlantLimitError`) the result keeps the optimised input's
    norms, ``baseline`` None and the refusal under ``baseline_refused``."""
    contour = res.contour
    base: FloatArray | None = hold(constant_speed(contour, res.duration_s, res.rate_hz), res.settle)
    out: dict[str, Any] = {}
    try:  # a machine that refuses the baseline does not lose the result
        twin.guard.check(base, twin.input_dt, "baseline")
    except PlantLimitError as exc:
        out["baseline_refused"] = str(exc)
        base = None
    inputs, names = ([res.r_m], ["optimised"]) if base is None else ([res.r_m, base], ["optimised", "baseline"])
    runs = twin.run(inputs, rng, names=names)
    out["twin_um"] = {
        "optimised": deviation_norms(contour, runs[0]).as_um(),
        "baseline": deviation_norms(contour, runs[1]).as_um() if base is not None else None,
    }
    return out


def tradeoff_on_twin(
    results: Mapping[float, Mapping[str, NDArray[Any]]],
    contours: Mapping[str, Contour],
    groups: Mapping[str, Sequence[str]],
    shapes: Sequence[str],
    t_grid_s: ArrayLike,
    cfg: OptimConfig,
    plant: PlantConfig,
    twin: Any,
    rng: np.random.Generator,
) -> tuple[dict[str, list[dict[str, Any]]], dict[str, dict[str, list[float]]]]:
    """Fig. 2.11 on the twin (:func:`ddtp.optim.tradeoff.tradeoff`): the non-optimised inputs are
    :func:`constant_speed_input` (projected onto the input limits, as Table 2.2's baseline), run on
    ``twin`` (a :class:`ddtp.plant.StageTwin`) group by group with one noise stream ``rng``, labelled
    ``<group> baseline <label>``.  Returns (points, curves)."""
    return tradeoff(
        results,
        contours,
        groups,
        shapes,
        t_grid_s,
        lambda c, t: constant_speed_input(c, t, cfg, plant),
        lambda g, inputs, labels: twin.run(inputs, rng, names=[f"{g} baseline {lab}" for lab in labels]),
    )


def part_summary(res: TwoStageResult, gamma_m: FloatArray, cfg: OptimConfig, model: str) -> dict[str, Any]:
    """What a user's part comes to: its name and length, a_max and tolerance, the rate and the held
    tail, the solvers' summary (:meth:`TwoStageResult.summary`), the deviation norms (2.11, µm) of the
    models' predicted output ``gamma_m`` ((M, 2) metres) under ``predicted_um``, and ``model``."""
    contour = res.contour
    return {
        "contour": contour.name,
        "length_m": contour.length,
        "a_max_m_s2": cfg.a_max_m_s2,
        "tolerance_m": cfg.tolerance_m,
        "rate_hz": res.rate_hz,
        "settle_s": res.settle / res.rate_hz,
        **res.summary(),
        "predicted_um": deviation_norms(contour, gamma_m).as_um(),
        "model": model,
    }


def part_metrics(summary: Mapping[str, Any]) -> dict[str, float]:
    """A part's summary (:func:`part_summary`, with :func:`twin_against_baseline`'s keys where run) flat
    for a tracking run: ``duration_s``, ``predicted_<norm>`` and, on the twin, ``twin_<norm>``."""
    out = {"duration_s": summary["duration_s"], **{f"predicted_{k}": v for k, v in summary["predicted_um"].items()}}
    if "twin_um" in summary:
        out.update({f"twin_{k}": v for k, v in summary["twin_um"]["optimised"].items()})
    return out
