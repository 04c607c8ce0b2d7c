"""The targets Xi and initial inputs u_0 of the Chapter 3 campaigns (Sec. 3.4, 3.6).

For a duration T (N = T rate + 1 samples), each initialisation gives (Xi, u_0):

- ``constant_speed``: Xi = the contour traced at constant path speed in T (the non-optimised case),
  u_0 = Xi projected onto the machine's input limits (as Chapter 2's baseline);
- ``stage1``: stage 1 (2.8) at the a_max whose time-optimal T_1 is just below T (:func:`search_a_max`:
  bisection in log a_max), with the input's acceleration limited to the ILC's a_max of (3.12e)
  (:func:`optim_for_ilc`: Chapter 2's stage 1 allows the machine's 39 m/s^2, whose time law asks for
  up to 20 m/s^2 of input acceleration, which no iterate of (3.12) may use), its time law stretched
  by T / T_1 (<= 1 % after the search) so that it lasts exactly T; Xi = the surrogate target (2.9) on
  that time law (the projection of the optimal-time trajectory onto the path, Sec. 3.6) and u_0 =
  stage 1's input resampled (both as Chapter 2 hands them to stage 2,
  :func:`ddtp.optim.two_stage.stage1_handover`);
- ``stage2_<name>``: stage 2 (2.10) from there with the network pair ``<name>`` (NL1 or NL2), same Xi.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from ddtp.config.schema import OptimConfig, PlantConfig
from ddtp.errors import ArgumentError
from ddtp.geometry.contour import Contour
from ddtp.geometry.references import constant_speed
from ddtp.ilc.settings import ILCSettings, grid_duration, samples_of
from ddtp.model.ann import AxisANN
from ddtp.optim.stage1 import Stage1Result, a_max_for_duration, solve_stage1
from ddtp.optim.stage2 import solve_stage2
from ddtp.optim.two_stage import project_input, stage1_handover, stage1_problem, stage2_problem
from ddtp.sysid import LTIModel

FloatArray = NDArray[np.float64]
CONSTANT_SPEED, STAGE1, STAGE2_PREFIX = "constant_speed", "stage1", "stage2_"


class _Campaign(Protocol):
    duration: str
    inits: Sequence[str]


def needed_inits(campaigns: Iterable[_Campaign]) -> dict[str, list[str]]:
    """Duration name -> the initialisations some campaign uses at it (each once, in the order first used)."""
    out: dict[str, list[str]] = {}
    for camp in campaigns:
        lst = out.setdefault(camp.duration, [])
        lst.extend(i for i in camp.inits if i not in lst)
    return out


def optim_for_ilc(optim: OptimConfig, plant: PlantConfig, settings: ILCSettings, a_max_m_s2: float) -> OptimConfig:
    """``optim`` with this a_max and the input's acceleration limited to the ILC's a_max (3.12e): the
    input limit margin becomes ``settings.a_max_m_s2`` over the machine's absolute limit."""
    return dataclasses.replace(
        optim, a_max_m_s2=a_max_m_s2, input_limit_margin=settings.a_max_m_s2 / plant.limits.a_abs_max_m_s2
    )


def stage1_at(
    contour: Contour, lti: LTIModel, optim: OptimConfig, plant: PlantConfig, settings: ILCSettings, a_max_m_s2: float
) -> Stage1Result:
    """Stage 1 (2.8) for ``contour`` at ``a_max_m_s2``, its input limited as the ILC's (:func:`optim_for_ilc`)."""
    return solve_stage1(stage1_problem(contour, lti, optim_for_ilc(optim, plant, settings, a_max_m_s2), plant))


def search_a_max(
    solve: Callable[[float], Stage1Result],
    duration_s: float,
    bracket: Sequence[float],
    iterations: int,
    log: Callable[[str], None] | None = None,
) -> tuple[float, Stage1Result, list[dict[str, float]]]:
    """The a_max whose stage-1 time T_1 is just below ``duration_s``
    (:func:`ddtp.optim.stage1.a_max_for_duration`: bisection in log a_max over ``bracket``).

    Returns
    -------
    (a_max, result, trace): the a_max found [m/s^2], its result, and every solve as
    ``{"a_max", "T_s", "success"}`` (success as 0.0 / 1.0).

    Raises
    ------
    ddtp.optim.stage1.DurationUnreachable
        When T_1 exceeds ``duration_s`` even at the bracket's top.
    """

    def logged(a: float) -> Stage1Result:
        r = solve(a)
        if log is not None:
            log(f"  stage 1 at a_max {a:.4f}: T {r.duration_s:.4f} s ({r.status})")
        return r

    a_max, best, trace = a_max_for_duration(logged, duration_s, bracket, iterations)
    return a_max, best, [{"a_max": a, "T_s": r.duration_s, "success": float(r.success)} for a, r in trace]


def initial_inputs(
    contour: Contour,
    lti: LTIModel,
    duration_s: float,
    inits: Sequence[str],
    optim: OptimConfig,
    plant: PlantConfig,
    settings: ILCSettings,
    bracket: Sequence[float],
    iterations: int,
    stage2_models: Mapping[str, tuple[AxisANN, AxisANN]],
    log: Callable[[str], None] | None = None,
) -> tuple[dict[str, FloatArray], dict[str, Any]]:
    """The targets and initial inputs ``inits`` (see the module's docstring) of one duration.

    Parameters
    ----------
    duration_s
        T, on the sample grid (:func:`ddtp.ilc.settings.grid_duration`).
    bracket, iterations
        The a_max search (:func:`search_a_max`) of the optimised initialisations.
    stage2_models
        ``<name>`` -> the network pair of ``stage2_<name>``.

    Returns
    -------
    (arrays, info): ``<init>/target`` and ``<init>/u0`` (N, 2) [m]; the duration, N and, where an
    initialisation is optimised, the a_max found, T_1, the stretch, the search, stage 2's statuses
    and timings.

    Raises
    ------
    ArgumentError
        An initialisation of none of these kinds, or a ``stage2_<name>`` without its network pair.
    ddtp.optim.stage1.DurationUnreachable
        Stage 1 needs more than the duration even at the bracket's top.
    """
    missing = [i for i in inits if i.startswith(STAGE2_PREFIX) and i.removeprefix(STAGE2_PREFIX) not in stage2_models]
    unknown = [i for i in inits if i not in (CONSTANT_SPEED, STAGE1) and not i.startswith(STAGE2_PREFIX)]
    if unknown:
        raise ArgumentError("inits", f"unknown initialisations {unknown} (constant_speed, stage1, stage2_<name>)")
    if missing:
        raise ArgumentError("stage2_models", f"no network pair for {missing} (it has {sorted(stage2_models)})")
    rate = float(plant.input_rate_hz)
    n = samples_of(duration_s, rate)
    arrays: dict[str, FloatArray] = {}
    info: dict[str, Any] = {"duration_s": duration_s, "samples": n, "inits": {}}
    if CONSTANT_SPEED in inits:
        xi = constant_speed(contour, duration_s, rate)
        arrays[f"{CONSTANT_SPEED}/target"] = xi
        arrays[f"{CONSTANT_SPEED}/u0"] = project_input(xi, rate, optim, plant)
    optimised = [i for i in inits if i != CONSTANT_SPEED]
    if not optimised:
        return arrays, info
    t0 = time.perf_counter()
    a_max, res1, trace = search_a_max(
        lambda a: stage1_at(contour, lti, optim, plant, settings, a), duration_s, bracket, iterations, log
    )
    oc = optim_for_ilc(optim, plant, settings, a_max)
    xi_bar, r1 = stage1_handover(contour, res1.stretched(duration_s), oc, plant, samples=n)
    info.update(
        {
            "a_max_m_s2": a_max,
            "stage1_T_s": res1.duration_s,
            "stretch": duration_s / res1.duration_s,
            "stage1_status": res1.status,
            "search": trace,
            "stage1_search_s": time.perf_counter() - t0,
        }
    )
    for init in optimised:
        arrays[f"{init}/target"] = xi_bar
        if init == STAGE1:
            arrays[f"{STAGE1}/u0"] = r1
            continue
        name = init.removeprefix(STAGE2_PREFIX)
        res2 = solve_stage2(stage2_problem(xi_bar, r1, stage2_models[name], oc, plant), oc.stage2)
        arrays[f"{init}/u0"] = res2.r_m
        info["inits"][init] = {"status": [a.status for a in res2.axes], "solve_s": res2.stats["solve_s"]}
        if log is not None:
            log(
                f"T {duration_s:.4f} s: stage 2 with {name}: {[a.status for a in res2.axes]}, {res2.stats['solve_s']:.1f} s"
            )
    return arrays, info


def campaign_inits(
    contour: Contour,
    lti: LTIModel,
    durations_s: Mapping[str, float],
    needs: Mapping[str, Sequence[str]],
    optim: OptimConfig,
    plant: PlantConfig,
    settings: ILCSettings,
    bracket: Sequence[float],
    iterations: int,
    stage2_models: Mapping[str, tuple[AxisANN, AxisANN]],
    log: Callable[[str], None] | None = None,
) -> tuple[dict[str, FloatArray], dict[str, dict[str, Any]]]:
    """:func:`initial_inputs` of every duration the campaigns use, each rounded to the sample grid
    (:func:`ddtp.ilc.settings.grid_duration`).

    Parameters
    ----------
    durations_s
        Duration name -> T [s] (before rounding).
    needs
        Duration name -> its initialisations (:func:`needed_inits`), in the order they are made.

    Returns
    -------
    (arrays, info): ``<duration>/<init>/target`` and ``/u0`` (N, 2) [m]; duration name -> the
    :func:`initial_inputs` info of that duration.

    Raises
    ------
    ArgumentError
        A duration name of ``needs`` without its T in ``durations_s``, and as :func:`initial_inputs`.
    """
    missing = [d for d in needs if d not in durations_s]
    if missing:
        raise ArgumentError("durations_s", f"no duration for {missing} (it has {sorted(durations_s)})")
    rate = float(plant.input_rate_hz)
    arrays: dict[str, FloatArray] = {}
    info: dict[str, dict[str, Any]] = {}
    for name, inits in needs.items():
        duration = grid_duration(durations_s[name], rate)
        got, info[name] = initial_inputs(
            contour, lti, duration, inits, optim, plant, settings, bracket, iterations, stage2_models, log
        )
        arrays.update({f"{name}/{k}": v for k, v in got.items()})
        if log is not None:
            log(f"{name}: T {duration:.4f} s, N {info[name]['samples']}, inits {list(inits)}")
    return arrays, info


def search_metrics(info: Mapping[str, Mapping[str, Any]]) -> dict[str, float]:
    """``<duration>_a_max`` [m/s^2] and ``<duration>_stretch`` of each duration of ``info``
    (:func:`campaign_inits`) that has an optimised initialisation: the numbers a run logs."""
    out: dict[str, float] = {}
    for name, i in info.items():
        if "a_max_m_s2" in i:
            out |= {f"{name}_a_max": i["a_max_m_s2"], f"{name}_stretch": i["stretch"]}
    return out


def stage2_networks(inits: Iterable[str]) -> list[str]:
    """The network names of the ``stage2_<name>`` initialisations among ``inits`` (each once, in order)."""
    out: list[str] = []
    for i in inits:
        if i.startswith(STAGE2_PREFIX) and i.removeprefix(STAGE2_PREFIX) not in out:
            out.append(i.removeprefix(STAGE2_PREFIX))
    return out
