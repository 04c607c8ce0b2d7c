"""The twin measured as the thesis measured its machine: the values the calibration targets of
:mod:`ddtp.plant.calibration` are checked on (:func:`ddtp.plant.calibration.twin_checks`).

:func:`measure` runs the calibration letter at constant speed (the time-indexed rms of Fig. 3.11 and
the tracking errors per axis), the letters' non-optimised curve (the T at which their pooled L2 reaches
the thesis's deviation, Sec. 2.5), repeated runs of one input and each axis at rest while the other
traces the letter; :func:`stage1_times` solves stage 1 (2.8) on the letter at two a_max with the
identified linear model.  Kept apart from :mod:`ddtp.plant.calibration`, whose checks need none of
the optimisation code.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ddtp.config.schema import OptimConfig, PlantConfig
from ddtp.geometry.contour import Contour, deviation_norms
from ddtp.geometry.references import constant_speed
from ddtp.ilc.obilc import rms_error_um
from ddtp.names import CH2_GROUPS
from ddtp.optim.stage1 import solve_stage1
from ddtp.optim.tradeoff import baseline_grid, constant_speed_curve, time_at_accuracy
from ddtp.optim.two_stage import constant_speed_input, project_input, stage1_problem
from ddtp.plant.twin import StageTwin
from ddtp.sysid import LTIModel

FloatArray = NDArray[np.float64]


def measure(
    plant: PlantConfig,
    optim: OptimConfig,
    contours: Mapping[str, Contour],
    thesis: Mapping[str, Any],
    seed: int = 0,
) -> tuple[dict[str, Any], dict[str, tuple[FloatArray, FloatArray]]]:
    """The twin's values :func:`ddtp.plant.calibration.twin_checks` checks (all but ``stage1``: :func:`stage1_times`), and the
    traces of the calibration figure (label -> (input, output)).

    ``plant.calibration`` names the letter and its duration; the letters' non-optimised curve is made as
    the trade-off's (:func:`ddtp.optim.tradeoff.constant_speed_curve` over ``optim.tradeoff``'s T grid,
    the inputs as the machine gets them, :func:`ddtp.optim.two_stage.constant_speed_input`) and read at
    the thesis's deviation; one seeded noise stream runs through all but the coupling runs."""
    cal = plant.calibration
    letter = contours[cal.letter]
    twin = StageTwin(plant)
    rate = float(plant.input_rate_hz)
    rng = np.random.default_rng(seed)
    values: dict[str, Any] = {}
    # the letter at constant speed, as the ILC's constant-speed start plays it (its input projected on the limits)
    xi = constant_speed(letter, cal.duration_s, rate)
    g = twin.run([project_input(xi, rate, optim, plant)], rng)[0]
    err = g - xi
    values["nominal"] = {
        "duration_s": cal.duration_s,
        "time_rms_um": rms_error_um(g, xi),
        "L2_um": deviation_norms(letter, g).L2 * 1e6,
        "tracking_sigma_x_um": float(err[:, 0].std() * 1e6),
        "tracking_sigma_y_um": float(err[:, 1].std() * 1e6),
    }
    runs = {f"T = {cal.duration_s:.3f} s: time-indexed rms {values['nominal']['time_rms_um']:.1f} µm": (xi, g)}
    # the letters' non-optimised curve, made as the trade-off makes it
    names = [n for n in CH2_GROUPS["letters"] if n in contours]
    tc = optim.tradeoff
    t_grid = baseline_grid(tc.baseline_duration_range_s, tc.baseline_points)
    l2 = constant_speed_curve(
        {n: contours[n] for n in names},
        t_grid,
        lambda c, t: constant_speed_input(c, t, optim, plant),
        lambda inputs, labels: twin.run(inputs, rng, names=labels),
    )
    dev = float(thesis["chapter_2_headlines"]["letters_tradeoff"]["deviation_um"])
    values["letters"] = {
        "shapes": names,
        "T_grid_s": [float(t) for t in t_grid],
        "L2_um": [v * 1e6 for v in l2],
        "deviation_um": dev,
        "T_at_deviation_s": time_at_accuracy(t_grid, np.array(l2) * 1e6, dev),
    }
    # repeatability: one input run repeat_runs times
    reps = np.array(twin.run([xi] * cal.repeat_runs, rng))
    spread = reps.std(axis=0, ddof=1).mean(axis=0)
    values["repeatability_um"] = {"x": float(spread[0] * 1e6), "y": float(spread[1] * 1e6)}
    # coupling: one axis traces the letter's component while the other holds its start, against both at
    # rest under the same noise draws (a fresh generator of one seed for each run), so the noise cancels
    rest = np.repeat(xi[:1], len(xi), axis=0)
    still = twin.run([rest], np.random.default_rng(seed + 1))[0]
    coupling = {}
    for resting, key in ((1, "x_to_y"), (0, "y_to_x")):
        r = xi.copy()
        r[:, resting] = xi[0, resting]
        out = twin.run([r], np.random.default_rng(seed + 1))[0]
        coupling[key] = float(np.sqrt(np.mean((out[:, resting] - still[:, resting]) ** 2)) * 1e6)
    values["coupling_um"] = coupling
    return values, runs


def stage1_times(
    letter: Contour, lti: LTIModel, optim: OptimConfig, plant: PlantConfig, a_max_pair: Sequence[float]
) -> dict[str, Any]:
    """Stage 1 (2.8) on the calibration letter with the identified model at the two a_max of
    ``a_max_pair`` (m/s^2): both T, the solver statuses, whether both converged, and T(second) / T(first)."""
    results = [
        solve_stage1(stage1_problem(letter, lti, dataclasses.replace(optim, a_max_m_s2=float(a)), plant))
        for a in a_max_pair
    ]
    return {
        "a_max_m_s2": [float(a) for a in a_max_pair],
        "T_s": [r.duration_s for r in results],
        "status": [str(r.status) for r in results],
        "converged": all(r.success for r in results),
        "ratio": results[1].duration_s / results[0].duration_s,
    }
