"""The two-stage method of Fig. 2.3: stage 1 (2.8) with the linear model, the surrogate target
(2.9), stage 2 (2.10) with the ANN, and the reference trajectory r handed to the machine.

One function, :func:`optimise`, used by the pipeline stages and by the user-contour command.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from ddtp.config.schema import OptimConfig, PlantConfig
from ddtp.errors import ConfigError
from ddtp.geometry.contour import Contour
from ddtp.geometry.references import constant_speed
from ddtp.io import atomic_path
from ddtp.model.ann import AxisANN
from ddtp.model.sensitivity import output_and_jacobian
from ddtp.optim.stage1 import Stage1Problem, Stage1Result, solve_stage1, surrogate_target
from ddtp.optim.stage2 import UM, Stage2Problem, Stage2Result, project_onto_input_limits, solve_stage2
from ddtp.parallel import process_map
from ddtp.sysid import LTIModel

FloatArray = NDArray[np.float64]


@dataclass
class TwoStageResult:
    """What the method hands over: the input at the machine's rate and what the models predict."""

    contour: Contour
    rate_hz: float
    settle: int  # samples of the held tail appended to r
    stage1: Stage1Result
    xi_bar_m: FloatArray  # (M, 2) surrogate target (2.9)
    r_stage1_m: FloatArray  # (M, 2) stage 1's input resampled at the rate (stage 2's start)
    stage2: Stage2Result | None
    wall_s: float = 0.0  # the whole of optimise(), set-up included

    @property
    def duration_s(self) -> float:
        return (len(self.xi_bar_m) - 1) / self.rate_hz

    @property
    def r_m(self) -> FloatArray:
        """The optimised input (stage 2's, else stage 1's) with the held tail: ready to run."""
        r = self.stage2.r_m if self.stage2 is not None else self.r_stage1_m
        return hold(r, self.settle)

    @property
    def success(self) -> bool:
        return self.stage1.success and (self.stage2 is None or self.stage2.success)

    def summary(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "duration_s": self.duration_s,
            "samples": len(self.xi_bar_m),
            "success": self.success,
            "stage1_status": self.stage1.status,
            "stage1_message": self.stage1.message,
            "stage1_iterations": self.stage1.stats["iterations"],
            "stage1_solve_s": self.stage1.stats["solve_s"],
            "stage1_points": self.stage1.stats["n_points"],
        }
        if self.stage2 is not None:
            out.update(
                {
                    "stage2_status": self.stage2.status,
                    "stage2_message": self.stage2.message,
                    "stage2_solve_s": self.stage2.stats["solve_s"],
                    "stage2_objective_um2": self.stage2.objective,
                    "stage2_iterations": {ax: a.stats["iterations"] for ax, a in zip("xy", self.stage2.axes)},
                }
            )
        return out


def hold(r: FloatArray, samples: int) -> FloatArray:
    """Append ``samples`` copies of the last input (the machine holds it after the end)."""
    return np.vstack([r, np.repeat(r[-1:], samples, axis=0)]) if samples > 0 else r


def check_limits(cfg: OptimConfig, plant: PlantConfig) -> None:
    """Refuse a_max <= 0 or above the machine's absolute limit, before anything runs."""
    if not cfg.a_max_m_s2 > 0:
        raise ConfigError("optim.a_max_m_s2", f"must be > 0, got {cfg.a_max_m_s2}")
    if cfg.a_max_m_s2 > plant.limits.a_abs_max_m_s2:
        raise ConfigError(
            "optim.a_max_m_s2",
            f"{cfg.a_max_m_s2} m/s^2 exceeds the machine's absolute limit "
            f"{plant.limits.a_abs_max_m_s2} m/s^2 (plant.limits.a_abs_max_m_s2)",
        )


def workspace_of(plant: PlantConfig) -> tuple[float, float, float, float]:
    w = plant.workspace
    return (w.x_min_m, w.x_max_m, w.y_min_m, w.y_max_m)


def stage1_problem(
    contour: Contour, lti: LTIModel, cfg: OptimConfig, plant: PlantConfig, n_points: int | None = None
) -> Stage1Problem:
    """(2.8) for ``contour``: N from the point spacing in tolerances, or ``n_points`` when given."""
    s1 = cfg.stage1
    n = (
        n_points
        if n_points is not None
        else int(np.ceil(contour.length / (s1.point_spacing_tolerances * cfg.tolerance_m))) + 1
    )
    return Stage1Problem(
        contour=contour,
        model=lti,
        n_points=max(n, 8),
        a_max_m_s2=cfg.a_max_m_s2,
        v_max_m_s=cfg.v_max_m_s,
        tolerance_m=cfg.tolerance_m,
        workspace_m=workspace_of(plant),
        initial_duration_s=1.0,
        smoothness_weight=s1.smoothness_weight / max(n - 2, 1),
        input_a_max_m_s2=cfg.input_limit_margin * plant.limits.a_abs_max_m_s2,
        settle_s=cfg.settle_s,
        settings=s1,
    )


def stage1_input(res1: Stage1Result, samples: int, cfg: OptimConfig, plant: PlantConfig) -> FloatArray:
    """Stage 1's input r(t_k) (linear between the points, as (2.8) defines it) at the machine's input
    rate, ``samples`` of them from t = 0, projected onto the input limits: stage 2's starting input."""
    rate = float(plant.input_rate_hz)
    t = np.arange(samples) / rate
    return project_input(np.column_stack([np.interp(t, res1.t_s, res1.r_m[:, j]) for j in range(2)]), rate, cfg, plant)


def stage2_problem(
    target_m: FloatArray, r_init_m: FloatArray, models: tuple[AxisANN, AxisANN], cfg: OptimConfig, plant: PlantConfig
) -> Stage2Problem:
    """(2.10) at the machine's input rate: the surrogate target, stage 1's input, the limits of conf/optim
    and the plant, the input held for ``settle_s`` after the end."""
    rate = float(plant.input_rate_hz)
    return Stage2Problem(
        target_m=target_m,
        r_init_m=r_init_m,
        models=models,
        dt_s=1.0 / rate,
        tolerance_m=cfg.tolerance_m,
        workspace_m=workspace_of(plant),
        v_max_m_s=cfg.v_max_m_s,
        a_max_m_s2=cfg.a_max_m_s2,
        input_v_max_m_s=cfg.v_max_m_s,
        input_a_max_m_s2=cfg.input_limit_margin * plant.limits.a_abs_max_m_s2,
        tail=int(round(cfg.settle_s * rate)),
    )


def stage1_handover(
    contour: Contour, res1: Stage1Result, cfg: OptimConfig, plant: PlantConfig, samples: int | None = None
) -> tuple[FloatArray, FloatArray]:
    """What stage 1 hands to stage 2 at the machine's input rate: the surrogate target Xi_bar (2.9)
    (through T plus the model's delay, or ``samples`` samples) and stage 1's input resampled on the same
    samples and projected onto the input limits (:func:`stage1_input`: it must obey them at the input
    rate too), each (M, 2) in metres."""
    xi_bar = surrogate_target(contour, res1, float(plant.input_rate_hz), samples=samples)
    return xi_bar, stage1_input(res1, len(xi_bar), cfg, plant)


def stage2_from_stage1(
    contour: Contour,
    res1: Stage1Result,
    models: tuple[AxisANN, AxisANN],
    cfg: OptimConfig,
    plant: PlantConfig,
    samples: int | None = None,
) -> Stage2Problem:
    """(2.10) started from stage 1's solution: :func:`stage1_handover`, then :func:`stage2_problem`
    (its ``target_m`` is Xi_bar, its ``r_init_m`` stage 1's resampled input)."""
    xi_bar, r1 = stage1_handover(contour, res1, cfg, plant, samples)
    return stage2_problem(xi_bar, r1, models, cfg, plant)


def constant_speed_input(contour: Contour, duration_s: float, cfg: OptimConfig, plant: PlantConfig) -> FloatArray:
    """The non-optimised input of duration T as the machine gets it: r(t) = Xi(t S / T) at the input rate
    (:func:`ddtp.geometry.references.constant_speed`), projected onto the input limits
    (:func:`project_input`: at a sharp corner the raw one asks for more than the machine accepts on short
    trajectories), with the held tail of ``settle_s``; (M, 2) metres."""
    rate = float(plant.input_rate_hz)
    return hold(
        project_input(constant_speed(contour, duration_s, rate), rate, cfg, plant), int(round(cfg.settle_s * rate))
    )


def optimise(
    contour: Contour,
    lti: LTIModel,
    models: tuple[AxisANN, AxisANN] | None,
    cfg: OptimConfig,
    plant: PlantConfig,
    refine_failed: bool = True,
) -> TwoStageResult:
    """Stage 1, the surrogate target at the input rate, and stage 2 (skipped if ``models`` is None, or
    if stage 1 did not converge and ``refine_failed`` is False: a study that scores only solved problems
    need not refine a failed one, which on a trajectory many times too long costs minutes)."""
    t0 = time.perf_counter()
    check_limits(cfg, plant)
    rate = float(plant.input_rate_hz)
    if models is not None:
        for m in models:
            if abs(m.spec.rate_hz - rate) > 1e-9:
                raise ConfigError(
                    "model.rate_hz",
                    f"the ANN {m.spec.name}/{m.spec.axis} runs at {m.spec.rate_hz} Hz, "
                    f"the machine's input at {rate} Hz",
                )
    res1 = solve_stage1(stage1_problem(contour, lti, cfg, plant))
    xi_bar, r1 = stage1_handover(contour, res1, cfg, plant)
    settle = int(round(cfg.settle_s * rate))
    res2 = None
    if models is not None and (refine_failed or res1.success):
        res2 = solve_stage2(stage2_problem(xi_bar, r1, models, cfg, plant), cfg.stage2)
    return TwoStageResult(
        contour=contour,
        rate_hz=rate,
        settle=settle,
        stage1=res1,
        xi_bar_m=xi_bar,
        r_stage1_m=r1,
        stage2=res2,
        wall_s=time.perf_counter() - t0,
    )


def optimise_many(
    cases: Sequence[tuple[Contour, OptimConfig]],
    lti: LTIModel,
    models: tuple[AxisANN, AxisANN] | None,
    plant: PlantConfig,
    workers: int = 0,
    refine_failed: bool = True,
) -> list[TwoStageResult]:
    """:func:`optimise` for each (contour, settings) case, the cases spread over processes
    (:func:`ddtp.parallel.process_map`; ``workers`` 0: one per core), results in order.  The
    longest contours go first, so that no worker is left with a long one at the end."""
    order = sorted(range(len(cases)), key=lambda k: -cases[k][0].length)
    done = process_map(
        _optimise_case, [(cases[k][0], lti, models, cases[k][1], plant, refine_failed) for k in order], workers
    )
    out: list[TwoStageResult] = [None] * len(cases)  # type: ignore[list-item]
    for k, res in zip(order, done):
        out[k] = res
    return out


def _optimise_case(
    args: tuple[Contour, LTIModel, tuple[AxisANN, AxisANN] | None, OptimConfig, PlantConfig, bool],
) -> TwoStageResult:
    return optimise(*args)


def project_input(r: FloatArray, rate: float, cfg: OptimConfig, plant: PlantConfig) -> FloatArray:
    """An input at the machine's rate projected onto its input limits (v_max, and the margin times
    the absolute acceleration limit), per axis: stage 1's resampled input, and the constant-speed
    baseline, whose corners ask for more than the machine accepts on short trajectories."""
    dt = 1.0 / rate
    v_in, a_in = cfg.v_max_m_s * dt * UM, cfg.input_limit_margin * plant.limits.a_abs_max_m_s2 * dt**2 * UM
    return np.column_stack([project_onto_input_limits(r[:, j] * UM, v_in, a_in) / UM for j in range(2)])


def predicted_output(
    r_m: FloatArray, rate_hz: float, models: tuple[AxisANN, AxisANN] | None, lti: LTIModel
) -> FloatArray:
    """The output the models predict for the input ``r_m`` ((M, 2) metres at ``rate_hz``): the ANN
    pair's, or without one the linear model's (stage 1's own model); (M, 2) metres."""
    if models is None:
        return lti.predict(r_m, 1.0 / rate_hz)
    return np.column_stack([output_and_jacobian(models[j], r_m[:, j], 0, jacobian=False)[0] for j in range(2)])


def write_reference(path: str | Path, res: TwoStageResult, gamma_m: FloatArray) -> None:
    """The reference file a machine is fed (atomically): r at the input rate with the held tail (t_s,
    r_x_m, r_y_m), the models' predicted output ``gamma_m`` and its distance to the contour (gamma_x_m,
    gamma_y_m, predicted_deviation_m), under one comment line naming the contour, the rate and the
    solvers' statuses."""
    r, rate = res.r_m, res.rate_hz
    frame = pd.DataFrame(
        {
            "t_s": np.arange(len(r)) / rate,
            "r_x_m": r[:, 0],
            "r_y_m": r[:, 1],
            "gamma_x_m": gamma_m[:, 0],
            "gamma_y_m": gamma_m[:, 1],
            "predicted_deviation_m": res.contour.distance(gamma_m),
        }
    )
    with atomic_path(path) as tmp:
        with open(tmp, "w") as fh:
            fh.write(
                f"# reference for '{res.contour.name}' at {rate:g} Hz; success={res.success}; {res.stage1.status}"
                f"{'; ' + res.stage2.status if res.stage2 else ''}\n"
            )
            frame.to_csv(fh, index=False, float_format="%.9g")
